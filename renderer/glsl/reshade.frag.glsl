#version 330 core
// A frame of a static view re-shaded from its visibility buffer (DESIGN §21, §29;
// renderer/gl/coherence.py). The classify pass listed, per pixel, the triangles visible at
// its samples, each with their number, and stored each one's barycentrics at the pixel's
// centre and at its 2×2 quad's other pixels'. Each triangle is shaded at the pixel centre
// from its three vertices' attributes, as the forward path would shade it there; the colours
// weighted by their counts are the resolve. The layers' GLSL is the forward path's: this
// frame's varyings of each corner (what the forward vertex program passes on, made by
// corners.frag.glsl) are interpolated; where texgen runs per fragment it runs here. What the
// forward path's quad of that triangle would give its derivatives (its helper lanes), each
// layer's probe rounds give the sampling wrapper (sampling.glsl): the layer run at the quad's
// other pixels first, on the same triangle.
layout(location = 0) out vec4 f_color;
uniform vec4 u_base_color;
uniform vec4 u_background;
uniform float u_sample_weight;  // 1 / samples per pixel
// the pixel (x, y)'s list: entries 4k…4k+3 at (3x, y + k·height), each triangle + 1 |
// count << 28, 0 ending it; entry j's barycentrics (float bits) at (3x + 1, y + j·height):
// (here, across x), and at (3x + 2, y + j·height): (across y, diagonal); side by side, so a
// pixel's reads share cache lines
uniform usampler2D u_entries;
uniform int u_height;
uniform int u_most;  // entries a list may hold, one a sample (≥ 1): a uniform, so that no
                     // compiler unrolls the loop
uniform sampler2D u_packed;  // this frame's varyings, {{ packs }} texel(s) a triangle (corners.frag.glsl)
int g_round = 0;  // 0: the pixel; 1, 2, 3: its quad's pixel across x, across y, diagonal
bvec2 g_odd;  // the pixel's column and row in its quad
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
{% include "sampling.glsl" %}
{% include "effects/" ~ layer.effect ~ ".frag.glsl" %}
{% include "layer.glsl" %}
{% endfor %}

// Entry ``j``'s colour at the pixel: triangle ``tri``'s.
vec4 shade(uint tri, int j) {
    ivec2 at = ivec2(3 * int(gl_FragCoord.x) + 1, int(gl_FragCoord.y) + j * u_height);
    vec4 here = uintBitsToFloat(texelFetch(u_entries, at, 0));  // here, across x
    int first = int(tri) * {{ packs }};
{% for p in range(packs) %}
    vec4 t{{ p }} = texelFetch(u_packed, ivec2((first + {{ p }}) % {{ corner_width }}, (first + {{ p }}) / {{ corner_width }}), 0);
{% endfor %}
{% macro interpolate(layer, b) %}
    {
        vec2 b = {{ b }};
        vec3 w = vec3(b, 1.0 - b.x - b.y);
{% for slot in packing if slot.layer == layer.index %}
        {{ slot.name }} = {{ slot.type }}({% for comp in slot.components %}dot(w, vec3({% for texel, ch in comp %}t{{ texel }}.{{ ch }}{{ ", " if not loop.last }}{% endfor %})){{ ", " if not loop.last }}{% endfor %});
{% endfor %}
    }
{% endmacro %}
{% set probing = layers | rejectattr("index", "in", lod_free) | list %}
{% if probing %}
    // the probe rounds: each layer at the quad's other pixels, on this triangle
    vec4 there = uintBitsToFloat(texelFetch(u_entries, at + ivec2(1, 0), 0));  // across y, diagonal
    uint probed = 0u;
{% for layer in probing %}
{% for r in (1, 2, 3) %}
    g_round = {{ r }};
{{ interpolate(layer, ("here.zw", "there.xy", "there.zw")[r - 1]) }}
    layer{{ layer.index }}(probed);
{% endfor %}
{% endfor %}
    g_round = 0;
{% endif %}
    vec4 color = u_base_color;
    uint mask = 0x80000000u;
{% for layer in layers %}
{{ interpolate(layer, "here.xy") }}
    color = combine_{{ layer.combine }}(color, layer{{ layer.index }}(mask), u_strength{{ layer.index }});
{% endfor %}
    return color;
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    g_odd = notEqual(px & 1, ivec2(0));
    vec4 sum = vec4(0.0);
    float covered = 0.0;
    // a loop, not unrolled code: llvmpipe leaves a loop once no lane goes on (a pixel
    // inside a triangle: one pass)
    uvec4 first = texelFetch(u_entries, ivec2(3 * px.x, px.y), 0);
    for (int j = 0; j < u_most; ++j) {
{% if lists > 1 %}
        uint e = j < 4 ? first[j & 3] : texelFetch(u_entries, ivec2(3 * px.x, px.y + (j >> 2) * u_height), 0)[j & 3];
{% else %}
        uint e = first[j];
{% endif %}
        if (e == 0u) break;
        float w = float(e >> 28) * u_sample_weight;
        sum += w * shade((e & 0x0FFFFFFFu) - 1u, j);
        covered += w;
    }
    f_color = sum + (1.0 - covered) * u_background;
}
