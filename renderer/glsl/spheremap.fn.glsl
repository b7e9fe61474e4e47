// Sphere-map math for layer {{ layer.index }} ({{ layer.sig[0] }} form): (s, t, valid).
{% set i = layer.index %}uniform mat3 u_ne{{ i }};
{% if layer.sig[0] == "reflection" %}uniform mat4 u_mv{{ i }};
{% endif %}vec3 sphere_stv{{ i }}(vec3 n_object, vec3 p) {
    vec3 n = safe_normalize(u_ne{{ i }} * n_object);
    float n_ok = dot(n, n) > 0.5 ? 1.0 : 0.0;
{% if layer.sig[0] == "normal" %}    return vec3(0.5 + 0.5 * n.xy, n_ok);
{% else %}    vec3 u = safe_normalize((u_mv{{ i }} * vec4(p, 1.0)).xyz);
    if (dot(u, u) < 0.5) u = vec3(0.0, 0.0, -1.0);
    vec3 r = u - 2.0 * n * dot(n, u);
    float m = 2.0 * sqrt(r.x * r.x + r.y * r.y + (r.z + 1.0) * (r.z + 1.0));
    if (m >= EPS_M) return vec3(r.xy / m + 0.5, n_ok);
    // the rim point towards r.xy, else n.xy, else (1, 0)
    vec2 d = r.xy;
    if (dot(d, d) <= EPS_RIM2) d = n.xy;
    d = dot(d, d) > EPS_RIM2 ? d * inversesqrt(dot(d, d)) : vec2(1.0, 0.0);
    return vec3(0.5 + 0.5 * d, 0.0);
{% endif %}}
