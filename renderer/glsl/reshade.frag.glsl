#version 420 core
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
// entry j of the pixel (x, y): two texels at (2x, y + j·height), side by side, so that a
// pixel's reads share cache lines (classify.frag.glsl)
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

// Triangle ``tri``'s colour at the pixel: its barycentrics ``b`` here and ``bx`` across x
// (the first component; the rest in the entry's second texel, at ``at`` + (1, 0)).
vec4 shade(uint tri, vec2 b, float bx, ivec2 at) {
    vec4 here = vec4(b, bx, 0.0);  // here, across x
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
    uvec4 rest = texelFetch(u_entries, at + ivec2(1, 0), 0);
    here.w = uintBitsToFloat(rest.x);
    vec2 by = uintBitsToFloat(rest.yz);
    vec4 there = vec4(by, here.zw + by - b + unpackHalf2x16(rest.w));  // across y, diagonal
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
    for (int j = 0; j < u_most; ++j) {
        ivec2 at = ivec2(2 * px.x, px.y + j * u_height);
        uvec4 head = texelFetch(u_entries, at, 0);
        uint e = head.x;
        float w = float((e >> 24) & 0x7Fu) * u_sample_weight;
        vec3 b = uintBitsToFloat(head.yzw);
        // (an entry of no samples — a background pixel's, in a block that has others — shades
        // triangle 0, weighted by nothing)
        vec4 color = shade(max(e & 0xFFFFFFu, 1u) - 1u, b.xy, b.z, at);
        sum += w > 0.0 ? w * color : vec4(0.0);
        covered += w;
        if ((e & 0x80000000u) != 0u) break;
    }
    f_color = sum + (1.0 - covered) * u_background;
}
