#version 420 core
// Each frame's varyings per triangle (renderer/gl/coherence.py): one fragment per triangle t
// (pixel t of rows {{ corner_width }} wide) runs what the forward vertex program passes on
// for its three corners (texels 3t + k of the corner textures): where texgen runs per vertex
// its outputs (texgen{i}() runs here), else its inputs. Stored densely as the signature's
// packing says ({{ packs }} RGBA texel(s) a triangle, from texel {{ packs }} · t of u_packed).
layout(rgba32f) uniform writeonly image2D u_packed;
uniform int u_triangles;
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
{% include "corner.glsl" %}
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
    uint tri = uint(gl_FragCoord.y) * {{ corner_width }}u + uint(gl_FragCoord.x);
    if (tri >= uint(u_triangles)) return;
{% for p in range(packs) %}
    vec4 t{{ p }} = vec4(0.0);
{% endfor %}
{% for k in range(3) %}
    {
        ivec2 at = corner(tri, {{ k }});
        in_position = texelFetch(u_corner_position, at, 0).xyz;
{% if "normal" in attributes %}
        in_normal = texelFetch(u_corner_normal, at, 0).xyz;
{% endif %}
{% if "uv" in attributes %}
        in_uv = texelFetch(u_corner_uv, at, 0).xy;
{% endif %}
{% include "vertex_layers.glsl" %}
{% for slot in packing %}
{% for comp in slot.components %}
        t{{ comp[k][0] }}.{{ comp[k][1] }} = {{ slot.name }}{{ ("." ~ "xyzw"[loop.index0]) if slot.type != "float" else "" }};
{% endfor %}
{% endfor %}
    }
{% endfor %}
    int first = int(tri) * {{ packs }};
{% for p in range(packs) %}
    imageStore(u_packed, ivec2((first + {{ p }}) % {{ corner_width }}, (first + {{ p }}) / {{ corner_width }}), t{{ p }});
{% endfor %}
}
