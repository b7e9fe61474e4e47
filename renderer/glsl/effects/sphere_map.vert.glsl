{% set i = layer.index %}
// Sphere mapping from eye-space normals ({{ layer.options.mode }} form).
void inputs{{ i }}(out vec3 n{% if layer.options.reflection %}, out vec3 p{% endif %}) {
    n = in_normal;
{% if layer.options.reflection %}
    p = in_position;
{% endif %}
}
