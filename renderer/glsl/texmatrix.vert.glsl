// Texture-matrix animation: (s', t') = K · src, K = A(t) composed with the source selection.
uniform mat4 u_k{{ layer.index }};
{% if layer.sig[0] == "normal_eye" %}uniform mat3 u_ne{{ layer.index }};
{% endif %}out vec2 v_st{{ layer.index }};
void texgen{{ layer.index }}() {
{% if layer.sig[0] == "uv" %}    vec4 src = vec4(in_uv, 0.0, 1.0);
{% elif layer.sig[0] in ("position_object", "position_eye") %}    vec4 src = vec4(in_position, 1.0);
{% elif layer.sig[0] == "normal_object" %}    vec4 src = vec4(safe_normalize(in_normal), 1.0);
{% else %}    vec4 src = vec4(safe_normalize(u_ne{{ layer.index }} * in_normal), 1.0);
{% endif %}    v_st{{ layer.index }} = (u_k{{ layer.index }} * src).xy;
}
