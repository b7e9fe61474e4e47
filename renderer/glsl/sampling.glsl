{#- Layer {{ layer.index }}'s sampling wrapper (DESIGN §29): the one way an effect's GLSL samples its
    texture at the LOD the screen gives (tex{i}) and takes a value's screen derivatives
    (ddx{i}, ddy{i}); no effect calls texture() or dFdx/dFdy itself. ``site`` (a literal,
    0 … {{ sites - 1 }}) names the call site; a site's value must not depend on what the wrapper
    returns elsewhere (no dependent reads).

    Forward: GLSL's implicit derivatives, the helper lanes of the triangle's 2×2 quad.
    Re-shade (renderer/gl/coherence.py): each pixel shades only its own triangles, so a
    quad's lanes hold other triangles. reshade.frag.glsl runs the layer first at the quad's
    three other pixels (probe rounds 1, 2, 3: across x, across y, diagonal; their
    barycentrics on this triangle stored by the classify pass), where the wrapper records
    each site's value and returns 0, then at the pixel (round 0), where it takes the forward
    path's differences: ddx/ddy the pixel's row and column partner's (llvmpipe's dFdx,
    dFdy), tex's LOD from the quad's top-right − top-left and bottom-left − top-left, through
    textureGrad (llvmpipe's implicit LOD: texture(s, st) is textureGrad(s, st, those) to a
    few ulp; tests/render/test_coherence_lod.py checks both). A layer whose sampler ignores
    the LOD (no mip filter, anisotropy 1: ``lod_free``) samples level 0: no probe rounds. -#}
{% set i = layer.index %}
{% if not reshade %}
vec4 tex{{ i }}(int site, sampler2D s, vec2 st) {
    return texture(s, st);
}
{% for T in ("float", "vec2", "vec3") %}
{{ T }} ddx{{ i }}(int site, {{ T }} v) {
    return dFdx(v);
}
{{ T }} ddy{{ i }}(int site, {{ T }} v) {
    return dFdy(v);
}
{% endfor %}
{% elif i in lod_free %}
vec4 tex{{ i }}(int site, sampler2D s, vec2 st) {
    return textureLod(s, st, 0.0);
}
{% for T in ("float", "vec2", "vec3") %}
{{ T }} ddx{{ i }}(int site, {{ T }} v) {
    return {{ T }}(0.0);
}
{{ T }} ddy{{ i }}(int site, {{ T }} v) {
    return {{ T }}(0.0);
}
{% endfor %}
{% else %}
{% for k in range(sites) %}
vec4 g_x{{ i }}_{{ k }}, g_y{{ i }}_{{ k }}, g_d{{ i }}_{{ k }};  // site {{ k }} at the pixel across x, y, diagonal
{% endfor %}
// In a probe round: ``v`` recorded at ``site``; false. At the pixel: its values at the
// quad's other pixels in ``x``, ``y``, ``d``; true.
bool quad{{ i }}(int site, vec4 v, out vec4 x, out vec4 y, out vec4 d) {
{% for k in range(sites) %}
    if (site == {{ k }}) {
        if (g_round == 1) g_x{{ i }}_{{ k }} = v;
        if (g_round == 2) g_y{{ i }}_{{ k }} = v;
        if (g_round == 3) g_d{{ i }}_{{ k }} = v;
        x = g_x{{ i }}_{{ k }};
        y = g_y{{ i }}_{{ k }};
        d = g_d{{ i }}_{{ k }};
    }
{% endfor %}
    return g_round == 0;
}
vec4 tex{{ i }}(int site, sampler2D s, vec2 st) {
    vec4 x, y, d;
    if (!quad{{ i }}(site, vec4(st, 0.0, 0.0), x, y, d)) return vec4(0.0);
    vec2 tl = g_odd.y ? (g_odd.x ? d.xy : y.xy) : (g_odd.x ? x.xy : st);
    vec2 tr = g_odd.y ? (g_odd.x ? y.xy : d.xy) : (g_odd.x ? st : x.xy);
    vec2 bl = g_odd.y ? (g_odd.x ? x.xy : st) : (g_odd.x ? d.xy : y.xy);
    return textureGrad(s, st, tr - tl, bl - tl);
}
{% for T, pad, sw in (("float", "vec4(v, 0.0, 0.0, 0.0)", "x"), ("vec2", "vec4(v, 0.0, 0.0)", "xy"), ("vec3", "vec4(v, 0.0)", "xyz")) %}
{{ T }} ddx{{ i }}(int site, {{ T }} v) {
    vec4 x, y, d;
    if (!quad{{ i }}(site, {{ pad }}, x, y, d)) return {{ T }}(0.0);
    return g_odd.x ? v - x.{{ sw }} : x.{{ sw }} - v;
}
{{ T }} ddy{{ i }}(int site, {{ T }} v) {
    vec4 x, y, d;
    if (!quad{{ i }}(site, {{ pad }}, x, y, d)) return {{ T }}(0.0);
    return g_odd.y ? v - y.{{ sw }} : y.{{ sw }} - v;
}
{% endfor %}
{% endif %}
