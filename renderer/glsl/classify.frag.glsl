#version 420 core
// The visibility buffer's per-pixel lists (renderer/gl/coherence.py), made once per job:
// the triangles visible at any of the {{ samples }} sample(s) of each pixel of this pixel's
// 2×2 quad, in one order for the whole quad (the re-shade's loop over them is quad-uniform),
// each packed as triangle + 1 | (this pixel's samples it holds) << 28; 0 ends the list.
// Entries 4k…4k+3 go to row y + k·height of u_lists (stored up to the one that ends it);
// the depth is 1 where the quad holds no triangle, 0.5 where at most four, else 0: the
// re-shade's passes test against it, so the first skips quads of background alone and the
// second all but those of more than four triangles (whole quads, never a lane of one: the
// derivatives).
{% if samples > 1 %}
uniform usampler2DMS u_ids;  // triangle + 1 per sample; 0 = background
{% else %}
uniform usampler2D u_ids;
{% endif %}
layout(rgba32ui) uniform writeonly uimage2D u_lists;
layout(rgba32f) uniform writeonly image2D u_bary;  // entries 0…3's barycentrics, two a texel
uniform vec2 u_ndc_scale;  // 2 / the size in pixels
{% include "barycentric.glsl" %}
vec4 g_b01 = vec4(0.0);
vec4 g_b23 = vec4(0.0);
{% set m = 4 * samples %}
// Unrolled, every index a constant: llvmpipe keeps a dynamically indexed local array in
// memory, gathered lane by lane ({{ m }} candidates: the quad's samples in a fixed order).
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    ivec2 quad = px & ~1;
{% if samples > 1 %}
    ivec2 size = textureSize(u_ids);
{% else %}
    ivec2 size = textureSize(u_ids, 0);
{% endif %}
    bvec2 odd = notEqual(px & 1, ivec2(0));
{% for p in range(4) %}
    ivec2 at{{ p }} = min(quad + ivec2({{ p % 2 }}, {{ p // 2 }}), size - 1);
    bool in{{ p }} = all(lessThan(quad + ivec2({{ p % 2 }}, {{ p // 2 }}), size));
    bool mine{{ p }} = odd == bvec2({{ "true" if p % 2 else "false" }}, {{ "true" if p // 2 else "false" }});
{% for s in range(samples) %}
    uint c{{ samples * p + s }} = in{{ p }} ? texelFetch(u_ids, at{{ p }}, {{ s }}).r : 0u;
{% endfor %}
{% endfor %}
    // first sight of each triangle, and this pixel's samples of it
{% for i in range(m) %}
    bool new{{ i }} = c{{ i }} != 0u{% for j in range(i) %} && c{{ i }} != c{{ j }}{% endfor %};
    uint count{{ i }} = 0u{% for p in range(4) %}{% for s in range(samples) %} + (mine{{ p }} && c{{ samples * p + s }} == c{{ i }} ? 1u : 0u){% endfor %}{% endfor %};
    uint v{{ i }} = new{{ i }} ? c{{ i }} | (count{{ i }} << 28) : 0u;
    int rank{{ i }} = {% if i == 0 %}0{% else %}rank{{ i - 1 }} + (new{{ i - 1 }} ? 1 : 0){% endif %};
{% endfor %}
    int n = rank{{ m - 1 }} + (new{{ m - 1 }} ? 1 : 0);
    // the list: the k-th first sight in slot k
{% for k in range(m) %}
    uint e{{ k }} = {% for i in range(k, m) %}(rank{{ i }} == {{ k }} && new{{ i }} ? v{{ i }} : 0u){{ " | " if not loop.last }}{% endfor %};
{% endfor %}
{% for k in range(lists) %}
    if (4 * {{ k }} <= n) {
        imageStore(u_lists, ivec2(px.x, px.y + {{ k }} * size.y), uvec4(e{{ 4 * k }}, e{{ 4 * k + 1 }}, e{{ 4 * k + 2 }}, e{{ 4 * k + 3 }}));
    }
{% endfor %}
    gl_FragDepth = n == 0 ? 1.0 : n <= 4 ? 0.5 : 0.0;  // see renderer/gl/coherence.py
    vec2 ndc = gl_FragCoord.xy * u_ndc_scale - 1.0;
    // the first entries' barycentrics (a loop: left once no lane needs the next)
    for (int k = 0; k < 4 && k < n; ++k) {
        uint e = k == 0 ? e0 : k == 1 ? e1 : k == 2 ? e2 : e3;
        vec3 b = triangle_barycentrics((e & 0x0FFFFFFFu) - 1u, ndc);
        if (k == 0) g_b01.xy = b.xy;
        else if (k == 1) g_b01.zw = b.xy;
        else if (k == 2) g_b23.xy = b.xy;
        else g_b23.zw = b.xy;
    }
    imageStore(u_bary, px, g_b01);
    if (n > 2) imageStore(u_bary, ivec2(px.x, px.y + size.y), g_b23);
}
