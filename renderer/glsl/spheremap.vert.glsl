// Sphere mapping from eye-space normals ({{ layer.sig[0] }} form).
uniform mat3 u_ne{{ layer.index }};
{% if layer.sig[0] == "reflection" %}uniform mat4 u_mv{{ layer.index }};
{% endif %}out vec2 v_st{{ layer.index }};
out float v_valid{{ layer.index }};
void texgen{{ layer.index }}() {
    vec3 n = safe_normalize(u_ne{{ layer.index }} * in_normal);
    float n_ok = dot(n, n) > 0.5 ? 1.0 : 0.0;
{% if layer.sig[0] == "normal" %}    v_st{{ layer.index }} = 0.5 + 0.5 * n.xy;
    v_valid{{ layer.index }} = n_ok;
{% else %}    vec3 u = safe_normalize((u_mv{{ layer.index }} * vec4(in_position, 1.0)).xyz);
    if (dot(u, u) < 0.5) u = vec3(0.0, 0.0, -1.0);
    vec3 r = u - 2.0 * n * dot(n, u);
    float m = 2.0 * sqrt(r.x * r.x + r.y * r.y + (r.z + 1.0) * (r.z + 1.0));
    if (m >= EPS_M) {
        v_st{{ layer.index }} = r.xy / m + 0.5;
        v_valid{{ layer.index }} = n_ok;
    } else {  // the rim point towards r.xy, else n.xy, else (1, 0)
        vec2 d = r.xy;
        if (dot(d, d) <= EPS_RIM2) d = n.xy;
        d = dot(d, d) > EPS_RIM2 ? d * inversesqrt(dot(d, d)) : vec2(1.0, 0.0);
        v_st{{ layer.index }} = 0.5 + 0.5 * d;
        v_valid{{ layer.index }} = 0.0;
    }
{% endif %}}
