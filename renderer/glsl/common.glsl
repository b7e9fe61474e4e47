const float EPS_Q = {{ eps_q }};
const float EPS_M = {{ eps_m }};
const float EPS_N2 = {{ eps_n2 }};
const float EPS_RIM2 = {{ eps_rim2 }};
// Where float32 holds no fraction (2^24): a texture coordinate beyond it names no texel
// better than this one, and times a texture's size it would overflow to infinity in the
// sampler (a NaN texel on llvmpipe)
const float COORD_MAX = 16777216.0;

// Unit vector, or zero where the input is shorter than EPS_N (never NaN).
vec3 safe_normalize(vec3 v) {
    float d = dot(v, v);
    return d > EPS_N2 ? v * inversesqrt(d) : vec3(0.0);
}
