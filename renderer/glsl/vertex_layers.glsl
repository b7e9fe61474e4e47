{#- Each layer's per-vertex work: its inputs gathered, then its texgen (a vertex-stage layer)
    or its inputs passed on for the fragment stage. The forward vertex program and the
    re-shade's corner pass both run it, so a corner's varyings are the vertex's. -#}
{% for layer in layers %}
    {
{% for v in layer.inputs %}
        {{ v.type }} {{ v.name }};
{% endfor %}
        inputs{{ layer.index }}({{ layer.names(layer.inputs) }});
{% if layer.stage == "vertex" %}
        texgen{{ layer.index }}({{ layer.names(layer.inputs) }}, {{ layer.varyings_of(layer.outputs) }});
{% else %}
{% for v in layer.inputs %}
        {{ layer.varying(v) }} = {{ v.name }};
{% endfor %}
{% endif %}
    }
{% endfor %}
