#version 330 core
// Each frame's varyings per triangle corner (renderer/gl/coherence.py): one fragment per
// corner 3 × triangle + k, at its texel of the corner textures ({{ corner_width }} a row).
// What the forward vertex program passes on: where texgen runs per vertex its outputs
// (texgen{i}() runs here), else its inputs; packed {{ packs }} RGBA texel(s) a corner.
{% for p in range(packs) %}
layout(location = {{ p }}) out vec4 f_pack{{ p }};
{% endfor %}
uniform sampler2D u_corner_position;
vec3 in_position;
{% if "normal" in attributes %}
uniform sampler2D u_corner_normal;
vec3 in_normal;
{% endif %}
{% if "uv" in attributes %}
uniform sampler2D u_corner_uv;
vec2 in_uv;
{% endif %}
{% include "common.glsl" %}
{% for layer in layers %}

// ---- layer {{ layer.index }}: {{ layer.effect }}, texgen per {{ layer.stage }}
{% include "effects/" ~ layer.effect ~ ".vert.glsl" %}
{% if layer.stage == "vertex" %}
{% include "effects/" ~ layer.effect ~ ".fn.glsl" %}
{% endif %}
{% for v in layer.varyings %}
{{ v.type }} {{ layer.varying(v) }};
{% endfor %}
{% endfor %}

void main() {
    ivec2 at = ivec2(gl_FragCoord.xy);
    in_position = texelFetch(u_corner_position, at, 0).xyz;
{% if "normal" in attributes %}
    in_normal = texelFetch(u_corner_normal, at, 0).xyz;
{% endif %}
{% if "uv" in attributes %}
    in_uv = texelFetch(u_corner_uv, at, 0).xy;
{% endif %}
{% include "vertex_layers.glsl" %}
{% for p in range(packs) %}
    f_pack{{ p }} = vec4(0.0);
{% endfor %}
{% for slot in packing %}
    f_pack{{ slot.texel }}.{{ slot.swizzle }} = {{ slot.name }};
{% endfor %}
}
