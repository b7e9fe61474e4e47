const float EPS_Q = {{ eps_q }};
const float EPS_M = {{ eps_m }};
const float EPS_N2 = {{ eps_n2 }};
const float EPS_RIM2 = {{ eps_rim2 }};

// Unit vector, or zero where the input is shorter than EPS_N (never NaN).
vec3 safe_normalize(vec3 v) {
    float d = dot(v, v);
    return d > EPS_N2 ? v * inversesqrt(d) : vec3(0.0);
}
