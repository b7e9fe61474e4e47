// Layer {{ layer.index }}'s colour from its varyings (texgen here where it runs per fragment);
// the forward and the re-shade fragment programs share it.
vec4 layer{{ layer.index }}(inout uint mask) {
{% if layer.stage == "fragment" %}
{% for v in layer.outputs %}
    {{ v.type }} {{ v.name }};
{% endfor %}
    texgen{{ layer.index }}({{ layer.varyings_of(layer.inputs) }}, {{ layer.names(layer.outputs) }});
    return sample{{ layer.index }}({{ layer.names(layer.outputs) }}, mask);
{% else %}
    return sample{{ layer.index }}({{ layer.varyings_of(layer.outputs) }}, mask);
{% endif %}
}
