#version 330 core
// A frame of a static view re-shaded from its visibility buffer (DESIGN §21;
// renderer/gl/coherence.py). The classify pass listed, per pixel, the triangles visible at
// any sample of the pixel's 2×2 quad — the same sequence in the quad's four pixels, so the
// loop below and every derivative in it are quad-uniform — each with the number of this
// pixel's samples it holds. Each triangle is shaded at the pixel centre from its three
// vertices' attributes with perspective-correct barycentrics, as the forward path's quad
// of that triangle (helper lanes included) would be; the colours weighted by their counts
// are the resolve. The layers' GLSL is the forward path's: this frame's varyings of each
// corner (what the forward vertex program passes on, made by corners.frag.glsl) are
// interpolated; where texgen runs per fragment it runs here.
layout(location = 0) out vec4 f_color;
uniform vec4 u_base_color;
uniform vec4 u_background;
{% if rest %}
uniform vec2 u_ndc_scale;  // 2 / the target's size in pixels
{% endif %}
uniform float u_sample_weight;  // 1 / samples per pixel
// entries 4k…4k+3 of the pixel (x, y) at (x, y + k·height): triangle + 1 | count << 28;
// 0 ends the list; the barycentrics of entries 0…3 at the pixel centre, made by the classify
// pass, two a texel at (x, y) and (x, y + height)
uniform usampler2D u_lists;
{% if not rest %}
uniform sampler2D u_bary;
{% endif %}
uniform int u_height;
uniform int u_first;  // 4: a uniform, so that no compiler unrolls the loop over the entries
{% include "barycentric.glsl" %}
{% for p in range(packs) %}
uniform sampler2D u_pack{{ p }};  // this frame's varyings per corner
{% endfor %}
{% include "common.glsl" %}
{% for mode in combines %}
{% include "combine_" ~ mode ~ ".glsl" %}
{% endfor %}
{% for layer in layers %}

// ---- layer {{ layer.index }}: {{ layer.effect }}, texgen per {{ layer.stage }}
{% if layer.stage == "fragment" %}
{% include "effects/" ~ layer.effect ~ ".fn.glsl" %}
{% endif %}
{% for v in layer.varyings %}
{{ v.type }} {{ layer.varying(v) }};  // interpolated by shade()
{% endfor %}
vec2 g_st{{ layer.index }} = vec2(0.0);
uniform {{ layer.sampler }} u_texture{{ layer.index }};
uniform float u_strength{{ layer.index }};
{% include "effects/" ~ layer.effect ~ ".frag.glsl" %}
{% include "layer.glsl" %}
{% endfor %}

vec4 shade(uint tri, vec3 b) {
{% for slot in packing %}
    {{ slot.name }} = {{ slot.type }}(0.0);
{% endfor %}
    for (int k = 0; k < 3; ++k) {
        ivec2 at = corner(tri, k);
{% for p in range(packs) %}
        vec4 pack{{ p }} = texelFetch(u_pack{{ p }}, at, 0);
{% endfor %}
{% for slot in packing %}
        {{ slot.name }} += b[k] * pack{{ slot.texel }}.{{ slot.swizzle }};
{% endfor %}
    }
    vec4 color = u_base_color;
    uint mask = 0x80000000u;
{% for layer in layers %}
    color = combine_{{ layer.combine }}(color, layer{{ layer.index }}(mask), u_strength{{ layer.index }});
{% endfor %}
    return color;
}

{% if not rest %}
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 sum = vec4(0.0);
    float covered = 0.0;
    // a loop, not unrolled code: llvmpipe runs a branch's code masked in every lane, but
    // leaves a loop once no lane goes on (an interior quad: one pass)
    uvec4 first = texelFetch(u_lists, px, 0);
    for (int j = 0; j < u_first; ++j) {
        uint e = first[j];
        if (e == 0u) break;
        vec4 two = texelFetch(u_bary, ivec2(px.x, px.y + (j >> 1) * u_height), 0);
        vec2 b = (j & 1) == 0 ? two.xy : two.zw;
        float w = float(e >> 28) * u_sample_weight;
        vec4 color = shade((e & 0x0FFFFFFFu) - 1u, vec3(b, 1.0 - b.x - b.y));
        sum += w > 0.0 ? w * color : vec4(0.0);  // a helper's colour may be anything
        covered += w;
    }
    f_color = sum + (1.0 - covered) * u_background;
}
{% else %}
// The entries past the fourth (a quad of more than four triangles: MSAA at small ones), in
// a second pass over those quads alone, added onto the first: Σ w · (colour − background).
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec2 ndc = gl_FragCoord.xy * u_ndc_scale - 1.0;
    vec4 sum = vec4(0.0);
    for (int j = u_first; j < {{ 4 * lists }}; ++j) {
        uint e = texelFetch(u_lists, ivec2(px.x, px.y + (j >> 2) * u_height), 0)[j & 3];
        if (e == 0u) break;
        uint tri = (e & 0x0FFFFFFFu) - 1u;
        float w = float(e >> 28) * u_sample_weight;
        vec4 color = shade(tri, triangle_barycentrics(tri, ndc));
        sum += w > 0.0 ? w * (color - u_background) : vec4(0.0);
    }
    f_color = sum;
}
{% endif %}
