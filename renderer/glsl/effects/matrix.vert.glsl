{% set i = layer.index %}
{% set o = layer.options %}
// Texture-matrix animation: (s', t') = K · src, K = A(t) composed with the source selection.
{% if o.source == "normal_eye" %}
uniform mat3 u_normal_eye{{ i }};
{% endif %}
void inputs{{ i }}(out vec3 src) {
{% if o.source == "uv" %}
    src = vec3(in_uv, 0.0);
{% elif o.source in ("position_object", "position_eye") %}
    src = in_position;
{% elif o.source == "normal_object" %}
    src = in_normal;
{% else %}
    src = u_normal_eye{{ i }} * in_normal;
{% endif %}
}
