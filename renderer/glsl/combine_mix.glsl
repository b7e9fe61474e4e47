vec4 combine_mix(vec4 c, vec4 s, float k) {
    return vec4(mix(c.rgb, s.rgb, clamp(s.a * k, 0.0, 1.0)), c.a);
}
