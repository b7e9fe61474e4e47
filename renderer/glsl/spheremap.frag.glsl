{% set i = layer.index %}{% if stage == "vertex" %}in vec2 v_st{{ i }};
in float v_valid{{ i }};
{% else %}{% include "spheremap.fn.glsl" %}
in vec3 v_n{{ i }};
in vec3 v_p{{ i }};
{% endif %}vec4 sample{{ i }}(inout uint mask) {
{% if stage == "vertex" %}    vec2 st = v_st{{ i }};
    float valid = v_valid{{ i }};
{% else %}    vec3 stv = sphere_stv{{ i }}(v_n{{ i }}, v_p{{ i }});
    vec2 st = stv.xy;
    float valid = stv.z;
{% endif %}    g_st{{ i }} = st;
    if (valid > 0.5) mask |= {{ layer.bit }}u;
    return texture(u_tex{{ i }}, st);
}
