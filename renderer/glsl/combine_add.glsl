vec4 combine_add(vec4 c, vec4 s, float k) { return vec4(c.rgb + s.rgb * s.a * k, c.a); }
