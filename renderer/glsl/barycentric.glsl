// The barycentrics of a pixel on a triangle, from the mesh per triangle corner: the
// visibility buffer's (renderer/gl/coherence.py).
{% include "corner.glsl" %}
uniform sampler2D u_corner_position;
uniform mat4 u_mvp;

// Perspective-correct barycentrics of the pixel at ``ndc`` on the triangle whose clip-space
// (x, y, w) are c0, c1, c2: the point Σ bᵢ cᵢ lies on the pixel's ray, (ndc, 1) · s, so
// b ∝ adj(c0 c1 c2) · (ndc, 1), normalised to sum 1 (no division by w: a vertex behind the
// eye is fine). Where the triangle is seen edge-on (sum 0) it is its centroid: never NaN.
vec3 barycentrics(vec3 c0, vec3 c1, vec3 c2, vec2 ndc) {
    vec3 p = vec3(ndc, 1.0);
    vec3 b = vec3(dot(cross(c1, c2), p), dot(cross(c2, c0), p), dot(cross(c0, c1), p));
    float sum = b.x + b.y + b.z;
    vec3 q = b / sum;
    return abs(sum) > 1e-30 && all(lessThan(abs(q), vec3(1e30))) ? q : vec3(1.0 / 3.0);
}

// The clip-space (x, y, w) of triangle ``tri``'s corner ``k``.
vec3 clip_corner(uint tri, int k) {
    return (u_mvp * vec4(texelFetch(u_corner_position, corner(tri, k), 0).xyz, 1.0)).xyw;
}
