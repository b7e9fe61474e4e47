#version 420 core
// The visibility buffer's per-pixel entries (renderer/gl/coherence.py), made once per job:
// the triangles visible at the {{ samples }} sample(s) of this pixel, in order of first sight,
// with the perspective-correct barycentrics of each at this pixel's centre (b) and at the
// centres of its 2×2 quad's other pixels (across x: bx, across y: by, diagonally: bd; the
// re-shade's derivatives), two components each (the third is 1 − their sum). Entry j of the
// pixel (x, y) is two RGBA32UI texels side by side, (2x, y + j·height) and (2x + 1, …):
//   (triangle + 1 | samples here << 24 | last << 31, b.x, b.y, bx.x) and
//   (bx.y, by.x, by.y, half floats of bd − (bx + by − b): what perspective adds to the
//   diagonal, small enough for 16 bits to keep the rest exact), floats as their bits.
// A background pixel stores one entry of no samples. The depth is 1 there, else 0.5: the
// re-shade's pass tests against it and skips the background.
{% if samples > 1 %}
uniform usampler2DMS u_ids;  // triangle + 1 per sample; 0 = background
{% else %}
uniform usampler2D u_ids;
{% endif %}
layout(rgba32ui) uniform writeonly uimage2D u_entries;
uniform vec2 u_ndc_scale;  // 2 / the size in pixels
{% include "barycentric.glsl" %}
{% set m = samples %}
// Unrolled, every index a constant: llvmpipe keeps a dynamically indexed local array in
// memory, gathered lane by lane.
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
{% if samples > 1 %}
    ivec2 size = textureSize(u_ids);
{% else %}
    ivec2 size = textureSize(u_ids, 0);
{% endif %}
{% for s in range(m) %}
    uint c{{ s }} = texelFetch(u_ids, px, {{ s }}).r;
{% endfor %}
    // first sight of each triangle, and its samples here
{% for i in range(m) %}
    bool new{{ i }} = c{{ i }} != 0u{% for j in range(i) %} && c{{ i }} != c{{ j }}{% endfor %};
    uint count{{ i }} = 0u{% for s in range(m) %} + (c{{ s }} == c{{ i }} ? 1u : 0u){% endfor %};
    uint v{{ i }} = new{{ i }} ? c{{ i }} | (count{{ i }} << 24) : 0u;
    int rank{{ i }} = {% if i == 0 %}0{% else %}rank{{ i - 1 }} + (new{{ i - 1 }} ? 1 : 0){% endif %};
{% endfor %}
    int n = rank{{ m - 1 }} + (new{{ m - 1 }} ? 1 : 0);
    // the list: the k-th first sight in slot k
{% for k in range(m) %}
    uint e{{ k }} = {% for i in range(k, m) %}(rank{{ i }} == {{ k }} && new{{ i }} ? v{{ i }} : 0u){{ " | " if not loop.last }}{% endfor %};
{% endfor %}
    gl_FragDepth = n == 0 ? 1.0 : 0.5;  // see renderer/gl/coherence.py
    vec2 ndc = gl_FragCoord.xy * u_ndc_scale - 1.0;
    bvec2 odd = notEqual(px & 1, ivec2(0));
    vec2 across = mix(u_ndc_scale, -u_ndc_scale, vec2(odd));  // to the quad's other column, row
    // each entry (a loop: left once no lane needs the next; a pixel of background stores one
    // that covers none of its samples)
    for (int k = 0; k < {{ m }} && (k < n || k == 0); ++k) {
        uint e = {% for k in range(m - 1) %}k == {{ k }} ? e{{ k }} : {% endfor %}e{{ m - 1 }};
        uint tri = (e & 0xFFFFFFu) - 1u;
        vec3 c0 = clip_corner(tri, 0), c1 = clip_corner(tri, 1), c2 = clip_corner(tri, 2);
        vec3 b = barycentrics(c0, c1, c2, ndc);
        vec3 bx = barycentrics(c0, c1, c2, ndc + vec2(across.x, 0.0));
        vec3 by = barycentrics(c0, c1, c2, ndc + vec2(0.0, across.y));
        vec3 bd = barycentrics(c0, c1, c2, ndc + across);
        uint last = k + 1 >= n ? 0x80000000u : 0u;
        uvec4 head = uvec4(e | last, floatBitsToUint(vec3(b.xy, bx.x)));
        uvec4 rest = uvec4(floatBitsToUint(vec3(bx.y, by.xy)), packHalf2x16(bd.xy - (bx.xy + by.xy - b.xy)));
        imageStore(u_entries, ivec2(2 * px.x, px.y + k * size.y), head);
        imageStore(u_entries, ivec2(2 * px.x + 1, px.y + k * size.y), rest);
    }
}
