vec4 combine_replace(vec4 c, vec4 s, float k) { return mix(c, s, clamp(k, 0.0, 1.0)); }
