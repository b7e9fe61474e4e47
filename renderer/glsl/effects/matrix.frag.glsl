{% set i = layer.index %}
vec4 sample{{ i }}(vec2 st, inout uint mask) {
    mask |= {{ layer.bit }}u;
    g_st{{ i }} = st;
    return tex{{ i }}(0, u_texture{{ i }}, st);
}
