{% set i = layer.index %}{% if stage == "vertex" %}in vec2 v_st{{ i }};
{% else %}in vec3 v_src{{ i }};
uniform mat4 u_k{{ i }};
{% endif %}vec4 sample{{ i }}(inout uint mask) {
    mask |= {{ layer.bit }}u;
{% if stage == "vertex" %}    vec2 st = v_st{{ i }};
{% else %}    vec3 src = v_src{{ i }};
{% if layer.sig[0].startswith("normal") %}    src = safe_normalize(src);
{% endif %}    vec2 st = (u_k{{ i }} * vec4(src, 1.0)).xy;
{% endif %}    g_st{{ i }} = st;
    return texture(u_tex{{ i }}, st);
}
