{% set i = layer.index %}
{% set o = layer.options %}
uniform mat3 u_normal_eye{{ i }};
{% if o.reflection %}
uniform mat4 u_modelview{{ i }};
{% endif %}
void texgen{{ i }}(vec3 n_object{% if o.reflection %}, vec3 p{% endif %}, out vec2 st, out float valid) {
    vec3 n = safe_normalize(u_normal_eye{{ i }} * n_object);
    valid = dot(n, n) > 0.5 ? 1.0 : 0.0;
{% if o.reflection %}
    vec3 u = safe_normalize((u_modelview{{ i }} * vec4(p, 1.0)).xyz);
    if (dot(u, u) < 0.5) u = vec3(0.0, 0.0, -1.0);
    vec3 r = u - 2.0 * n * dot(n, u);
    float m = 2.0 * sqrt(r.x * r.x + r.y * r.y + (r.z + 1.0) * (r.z + 1.0));
    if (m >= EPS_M) {
        st = r.xy / m + 0.5;
        return;
    }
    // the rim point towards r.xy, else n.xy, else (1, 0)
    vec2 d = r.xy;
    if (dot(d, d) <= EPS_RIM2) d = n.xy;
    d = dot(d, d) > EPS_RIM2 ? d * inversesqrt(dot(d, d)) : vec2(1.0, 0.0);
    st = 0.5 + 0.5 * d;
    valid = 0.0;
{% else %}
    st = 0.5 + 0.5 * n.xy;
{% endif %}
}
