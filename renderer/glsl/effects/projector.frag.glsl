{% set i = layer.index %}
{% set o = layer.options %}
uniform vec4 u_border_color{{ i }};
vec4 sample{{ i }}(
{%- if o.divide == "vertex" %}vec2 st, float ok, float rq{% else %}vec4 stq{% endif %}
{%- if o.face %}, float face{% endif %}, inout uint mask) {
{% if o.divide == "vertex" %}
    bool inside = ok > 0.5;
{% if o.depth_clip %}
    inside = inside && rq >= 0.0 && rq <= 1.0;
{% endif %}
{% else %}
    vec2 st = stq.xy / max(stq.w, EPS_Q);
    bool inside = stq.w > EPS_Q;
{% if o.depth_clip %}
    inside = inside && stq.z >= 0.0 && stq.z <= stq.w;
{% endif %}
{% endif %}
{% if o.face %}
    inside = inside && face > 0.0;
{% endif %}
    // Sample unconditionally (derivatives stay defined), with q kept positive; select after.
    g_st{{ i }} = st;
    vec4 c = texture(u_texture{{ i }}, st);
    if (!inside) return u_border_color{{ i }};
    if (all(greaterThanEqual(st, vec2(0.0))) && all(lessThanEqual(st, vec2(1.0)))) mask |= {{ layer.bit }}u;
{% if o.backface == "lighting" %}
    c.rgb *= clamp(face, 0.0, 1.0);
{% endif %}
    return c;
}
