{% set i = layer.index %}
{% set o = layer.options %}
uniform vec4 u_border_color{{ i }};
{% if o.falloff != "none" %}
uniform float u_falloff_range{{ i }};
{% endif %}
{% if o.soft %}
uniform float u_edge_softness{{ i }};
{% endif %}
{% if o.occlusion != "none" %}
uniform sampler2D u_depth{{ i }};  // the depth pass from the projector: one level, nearest (no LOD)
uniform float u_depth_bias{{ i }};
{% if o.taps %}
uniform float u_depth_texel{{ i }};
{% endif %}
// The fraction of depth-map taps ({{ 2 * o.taps + 1 }} × {{ 2 * o.taps + 1 }}) that the fragment at depth z is not behind.
// z is clamped to the map's range as the depth pass clamps (beyond the far plane: 1).
float projector_lit{{ i }}(vec2 st, float z_in) {
    float z = clamp(z_in, 0.0, 1.0);
{% if not o.taps %}
    return z - u_depth_bias{{ i }} <= textureLod(u_depth{{ i }}, st, 0.0).r ? 1.0 : 0.0;
{% else %}
    float lit = 0.0;
    for (int y = -{{ o.taps }}; y <= {{ o.taps }}; ++y) {
        for (int x = -{{ o.taps }}; x <= {{ o.taps }}; ++x) {
            float d = textureLod(u_depth{{ i }}, st + vec2(x, y) * u_depth_texel{{ i }}, 0.0).r;
            lit += z - u_depth_bias{{ i }} <= d ? 1.0 : 0.0;
        }
    }
    return lit / {{ ((2 * o.taps + 1) * (2 * o.taps + 1)) }}.0;
{% endif %}
}
{% endif %}
vec4 sample{{ i }}(
{%- if o.divide == "vertex" %}vec2 st, float ok, float rq{% else %}vec4 stq{% endif %}
{%- if o.face %}, float face{% endif %}{% if o.falloff != "none" %}, float dist{% endif %}, inout uint mask) {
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
    vec4 c = tex{{ i }}(0, u_texture{{ i }}, st);
    if (!inside) return u_border_color{{ i }};
    bool valid = all(greaterThanEqual(st, vec2(0.0))) && all(lessThanEqual(st, vec2(1.0)));
{% if o.occlusion != "none" %}
    float lit = projector_lit{{ i }}(st, {% if o.divide == "vertex" %}rq{% else %}stq.z / max(stq.w, EPS_Q){% endif %});
    c = mix(u_border_color{{ i }}, c, lit);
    valid = valid && lit >= 0.5;
{% endif %}
    if (valid) mask |= {{ layer.bit }}u;
{% if o.soft %}
    // fade to the border colour over edge_softness of the half-width, per axis
    vec2 inner = clamp((1.0 - abs(2.0 * st - 1.0)) / u_edge_softness{{ i }}, 0.0, 1.0);
    c = mix(u_border_color{{ i }}, c, inner.x * inner.y);
{% endif %}
{% if o.backface == "lighting" %}
    c.rgb *= clamp(face, 0.0, 1.0);
{% endif %}
{% if o.falloff == "linear" %}
    c.rgb *= clamp(1.0 - dist / u_falloff_range{{ i }}, 0.0, 1.0);
{% elif o.falloff == "inverse_square" %}
    // (range / d)², 1 within range — as a ratio in [0, 1] first: range² overflows float32
    // past 1.8e19 (the schema allows 1e150), and inf / inf is NaN
    float k = u_falloff_range{{ i }} / max(dist, u_falloff_range{{ i }});
    c.rgb *= k * k;
{% endif %}
    return c;
}
