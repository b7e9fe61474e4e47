in vec2 v_st{{ layer.index }};
in float v_valid{{ layer.index }};
vec4 sample{{ layer.index }}(inout uint mask) {
    if (v_valid{{ layer.index }} > 0.5) mask |= {{ layer.bit }}u;
    return texture(u_tex{{ layer.index }}, v_st{{ layer.index }});
}
