{% set i = layer.index %}{% set face = layer.sig[0] != "none" %}{% set here = stage == "vertex" or divide == "vertex" %}{% if here %}{% if divide == "vertex" %}in vec2 v_st{{ i }};
in float v_ok{{ i }};
in float v_rq{{ i }};
{% else %}in vec4 v_stq{{ i }};
{% endif %}{% if face %}in float v_face{{ i }};
{% endif %}{% else %}{% include "projector.fn.glsl" %}
in vec3 v_p{{ i }};
{% if face %}in vec3 v_n{{ i }};
{% endif %}{% endif %}uniform vec4 u_border{{ i }};
vec4 sample{{ i }}(inout uint mask) {
{% if divide == "vertex" %}    vec2 st = v_st{{ i }};
    bool ok = v_ok{{ i }} > 0.5;
{% if layer.sig[2] %}    ok = ok && v_rq{{ i }} >= 0.0 && v_rq{{ i }} <= 1.0;
{% endif %}{% else %}{% if here %}    vec4 stq = v_stq{{ i }};
{% else %}    vec4 stq = projector_stq{{ i }}(v_p{{ i }});
{% endif %}    vec2 st = stq.xy / max(stq.w, EPS_Q);
    bool ok = stq.w > EPS_Q;
{% if layer.sig[2] %}    ok = ok && stq.z >= 0.0 && stq.z <= stq.w;
{% endif %}{% endif %}{% if face %}{% if here %}    float facing = v_face{{ i }};
{% else %}    float facing = projector_face{{ i }}(v_p{{ i }}, v_n{{ i }});
{% endif %}    ok = ok && facing > 0.0;
{% endif %}    // Sample unconditionally (derivatives stay defined), with q kept positive; select after.
    g_st{{ i }} = st;
    vec4 c = texture(u_tex{{ i }}, st);
    if (!ok) return u_border{{ i }};
    if (all(greaterThanEqual(st, vec2(0.0))) && all(lessThanEqual(st, vec2(1.0)))) mask |= {{ layer.bit }}u;
{% if layer.sig[0] == "lighting" %}    c.rgb *= clamp(facing, 0.0, 1.0);
{% endif %}    return c;
}
