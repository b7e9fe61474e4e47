{% set i = layer.index %}
vec4 sample{{ i }}(vec2 st, float valid, inout uint mask) {
    g_st{{ i }} = st;
    if (valid > 0.5) mask |= {{ layer.bit }}u;
    return tex{{ i }}(0, u_texture{{ i }}, st);
}
