{% set i = layer.index %}
// Projective texturing: (s, t, r, q) = B·P·L·M · p, divided by q per fragment (or per vertex,
// the affine artifact).
void inputs{{ i }}(out vec3 p{% if layer.options.face %}, out vec3 n{% endif %}) {
    p = in_position;
{% if layer.options.face %}
    n = in_normal;
{% endif %}
}
