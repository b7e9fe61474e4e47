#version 330 core
// Fragment program assembled from the layers a scene uses (renderer/gl/programs.py).
// Per layer: where texgen runs per fragment, texgen{i}() computes the outputs from the
// interpolated inputs here; sample{i}() samples with the outputs.
layout(location = 0) out vec4 f_color;
layout(location = 1) out uint f_mask;  // bit i: layer i valid here; bit 31: geometry
{% if probe is not none %}
layout(location = 2) out vec4 f_probe;  // layer {{ probe }}'s (s, t) and the triangle, for accuracy runs
{% endif %}
{% if not bake %}
uniform vec4 u_base_color;
{% endif %}
{% include "common.glsl" %}
{% for mode in combines %}
{% include "combine_" ~ mode ~ ".glsl" %}
{% endfor %}
{% for layer in layers %}

// ---- layer {{ layer.index }}: {{ layer.effect }}, texgen per {{ layer.stage }}
{% for v in layer.varyings %}
in {{ v.type }} {{ layer.varying(v) }};
{% endfor %}
vec2 g_st{{ layer.index }} = vec2(0.0);  // the (s, t) it sampled (read only by a probe)
uniform {{ layer.sampler }} u_texture{{ layer.index }};
uniform float u_strength{{ layer.index }};
{% if layer.stage == "fragment" %}
{% include "effects/" ~ layer.effect ~ ".fn.glsl" %}
{% endif %}
{% include "sampling.glsl" %}
{% include "effects/" ~ layer.effect ~ ".frag.glsl" %}
{% include "layer.glsl" %}
{% endfor %}

void main() {
{% if bake %}
    // a bake (DESIGN §14): the layer's colour × strength where it applies, else 0
    uint mask = 0u;
    vec4 s = layer0(mask);
    f_color = (mask & 1u) != 0u ? vec4(s.rgb * u_strength0, s.a) : vec4(0.0);
    f_mask = mask | 0x80000000u;
{% else %}
    vec4 c = u_base_color;
    uint mask = 0x80000000u;
{% for layer in layers %}
    c = combine_{{ layer.combine }}(c, layer{{ layer.index }}(mask), u_strength{{ layer.index }});
{% endfor %}
    f_color = c;
    f_mask = mask;
{% endif %}
{% if probe is not none %}
    f_probe = vec4(g_st{{ probe }}, float(gl_PrimitiveID), 1.0);
{% endif %}
}
