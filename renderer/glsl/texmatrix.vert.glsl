// Texture-matrix animation: (s', t') = K · src, K = A(t) composed with the source selection.
// Vertex stage: K · src per vertex; fragment stage: src interpolated, K applied per pixel.
{% set i = layer.index %}{% set source = layer.sig[0] %}{% if source == "normal_eye" %}uniform mat3 u_ne{{ i }};
{% endif %}{% if stage == "vertex" %}uniform mat4 u_k{{ i }};
out vec2 v_st{{ i }};
{% else %}out vec3 v_src{{ i }};
{% endif %}void texgen{{ i }}() {
{% if source == "uv" %}    vec3 src = vec3(in_uv, 0.0);
{% elif source in ("position_object", "position_eye") %}    vec3 src = in_position;
{% elif source == "normal_object" %}    vec3 src = in_normal;
{% else %}    vec3 src = u_ne{{ i }} * in_normal;
{% endif %}{% if stage == "vertex" %}{% if source.startswith("normal") %}    src = safe_normalize(src);
{% endif %}    v_st{{ i }} = (u_k{{ i }} * vec4(src, 1.0)).xy;
{% else %}    v_src{{ i }} = src;
{% endif %}}
