in vec2 v_st{{ layer.index }};
vec4 sample{{ layer.index }}(inout uint mask) {
    mask |= {{ layer.bit }}u;
    return texture(u_tex{{ layer.index }}, v_st{{ layer.index }});
}
