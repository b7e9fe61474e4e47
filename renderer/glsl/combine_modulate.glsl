vec4 combine_modulate(vec4 c, vec4 s, float k) { return c * mix(vec4(1.0), s, k); }
