in vec4 v_stq{{ layer.index }};
{% if layer.sig[0] != "none" %}in float v_face{{ layer.index }};
{% endif %}uniform vec4 u_border{{ layer.index }};
vec4 sample{{ layer.index }}(inout uint mask) {
    vec4 stq = v_stq{{ layer.index }};
    // Sample unconditionally (derivatives stay defined), with q kept positive; select after.
    vec4 c = texture(u_tex{{ layer.index }}, stq.xy / max(stq.w, EPS_Q));
    bool ok = stq.w > EPS_Q;
{% if layer.sig[0] != "none" %}    ok = ok && v_face{{ layer.index }} > 0.0;
{% endif %}{% if layer.sig[2] %}    ok = ok && stq.z >= 0.0 && stq.z <= stq.w;
{% endif %}    if (!ok) return u_border{{ layer.index }};
    vec2 st = stq.xy / stq.w;
    if (all(greaterThanEqual(st, vec2(0.0))) && all(lessThanEqual(st, vec2(1.0)))) mask |= {{ layer.bit }}u;
{% if layer.sig[0] == "lighting" %}    c.rgb *= clamp(v_face{{ layer.index }}, 0.0, 1.0);
{% endif %}    return c;
}
