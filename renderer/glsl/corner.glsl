// The mesh per triangle corner: corner k of triangle t is texel 3 × t + k,
// {{ corner_width }} texels a row (renderer/gl/coherence.py).
ivec2 corner(uint tri, int k) {
    int c = 3 * int(tri) + k;
    return ivec2(c % {{ corner_width }}, c / {{ corner_width }});
}
