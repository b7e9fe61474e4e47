#version 420 core
// The visibility buffer's per-pixel lists (renderer/gl/coherence.py), made once per job:
// the triangles visible at any of the {{ samples }} sample(s) of each pixel of this pixel's
// 2×2 quad, in one order for the whole quad (the re-shade's loop over them is quad-uniform),
// each packed as triangle + 1 | (this pixel's samples it holds) << 28; 0 ends the list.
// Entries 4k…4k+3 go to row y + k·height of u_lists (stored up to the one that ends it).
{% if samples > 1 %}
uniform usampler2DMS u_ids;  // triangle + 1 per sample; 0 = background
{% else %}
uniform usampler2D u_ids;
{% endif %}
layout(rgba32ui) uniform writeonly uimage2D u_lists;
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
}
