{% set i = layer.index %}
// Environment mapping ({{ layer.options.mapping }}, {{ layer.options.vector }}): object normal{% if layer.options.reflection %} and position{% endif %}.
void inputs{{ i }}(out vec3 n{% if layer.options.reflection %}, out vec3 p{% endif %}) {
    n = in_normal;
{% if layer.options.reflection %}
    p = in_position;
{% endif %}
}
