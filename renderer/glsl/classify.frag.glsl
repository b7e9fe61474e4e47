#version 420 core
// The visibility buffer's per-pixel lists (renderer/gl/coherence.py), made once per job:
// the triangles visible at any of the {{ samples }} sample(s) of each pixel of this pixel's
// 2×2 quad, in one order for the whole quad (the re-shade's loop over them is quad-uniform),
// each packed as triangle + 1 | (this pixel's samples it holds) << 28; 0 ends the list.
// Entries 4k…4k+3 go to row y + k·height of u_lists (stored up to the one that ends it);
// the depth is 0 where the quad holds a triangle, else 1: the re-shade's depth test skips
// the quads of background alone (a whole quad, never a lane of it: the derivatives).
{% if samples > 1 %}
uniform usampler2DMS u_ids;  // triangle + 1 per sample; 0 = background
{% else %}
uniform usampler2D u_ids;
{% endif %}
layout(rgba32ui) uniform writeonly uimage2D u_lists;
layout(rgba32f) uniform writeonly image2D u_bary;  // entries 0…3's barycentrics, two a texel
uniform vec2 u_ndc_scale;  // 2 / the size in pixels
{% include "barycentric.glsl" %}
const int N = {{ samples }};
const int M = {{ 4 * lists }};  // 4 pixels × N samples: the most a quad can hold

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    ivec2 quad = px & ~1;
{% if samples > 1 %}
    ivec2 size = textureSize(u_ids);
{% else %}
    ivec2 size = textureSize(u_ids, 0);
{% endif %}
    uint ids[M];
    uint counts[M];
    for (int j = 0; j < M; ++j) {
        ids[j] = 0u;
        counts[j] = 0u;
    }
    int n = 0;
    for (int p = 0; p < 4; ++p) {
        ivec2 at = quad + ivec2(p & 1, p >> 1);
        if (any(greaterThanEqual(at, size))) continue;
        bool mine = at == px;
        for (int s = 0; s < N; ++s) {
            uint id = texelFetch(u_ids, at, s).r;
            if (id == 0u) continue;
            int j = 0;
            while (j < n && ids[j] != id) ++j;
            if (j == n) {
                ids[n] = id;
                ++n;
            }
            if (mine) counts[j] += 1u;
        }
    }
    for (int k = 0; k < {{ lists }} && 4 * k <= n; ++k) {
        uvec4 e;
        for (int c = 0; c < 4; ++c) e[c] = ids[4 * k + c] | (counts[4 * k + c] << 28);
        imageStore(u_lists, ivec2(px.x, px.y + k * size.y), e);
    }
    gl_FragDepth = n > 0 ? 0.0 : 1.0;
    vec2 ndc = gl_FragCoord.xy * u_ndc_scale - 1.0;
    for (int k = 0; k < 2 && 2 * k < n; ++k) {
        vec3 b0 = triangle_barycentrics(ids[2 * k] - 1u, ndc);
        vec3 b1 = 2 * k + 1 < n ? triangle_barycentrics(ids[2 * k + 1] - 1u, ndc) : vec3(0.0);
        imageStore(u_bary, ivec2(px.x, px.y + k * size.y), vec4(b0.xy, b1.xy));
    }
}
