{% set i = layer.index %}
{% set m = layer.options.mapping %}
vec4 sample{{ i }}(vec3 dir, float valid, inout uint mask) {
    vec3 d = safe_normalize(dir);
    if (dot(d, d) < 0.5) d = vec3(0.0, 0.0, -1.0);  // directions interpolated to nothing
    if (valid > 0.5) mask |= {{ layer.bit }}u;
    vec3 ddx = ddx{{ i }}(0, d);
    vec3 ddy = ddy{{ i }}(0, d);
{% if m == "cube" %}
    vec3 a = abs(d);
    float ma = max(a.x, max(a.y, a.z));
    vec2 sc = a.x >= a.y && a.x >= a.z ? vec2(d.x > 0.0 ? -d.z : d.z, -d.y)
            : a.y >= a.z ? vec2(d.x, d.y > 0.0 ? d.z : -d.z)
            : vec2(d.z > 0.0 ? d.x : -d.x, -d.y);
    g_st{{ i }} = 0.5 * (sc / ma + 1.0);
    return textureGrad(u_texture{{ i }}, d, ddx, ddy);
{% elif m == "equirect" %}
    // s = 0.5 + atan2(x, −z)/2π, t = 0.5 + asin(y)/π; the gradients by the chain rule, so
    // the wrap at s = 0/1 does not pick the smallest mip level
    float rho2 = d.x * d.x + d.z * d.z;
    float s = rho2 > 1e-24 ? 0.5 + atan(d.x, -d.z) * 0.15915494309189535 : 0.5;
    float t = 0.5 + asin(clamp(d.y, -1.0, 1.0)) * 0.3183098861837907;
    float inv = 1.0 / max(rho2, 1e-12);
    float inv_c = inversesqrt(max(rho2, 1e-12));
    vec2 gx = vec2((d.x * ddx.z - d.z * ddx.x) * inv * 0.15915494309189535, ddx.y * inv_c * 0.3183098861837907);
    vec2 gy = vec2((d.x * ddy.z - d.z * ddy.x) * inv * 0.15915494309189535, ddy.y * inv_c * 0.3183098861837907);
    g_st{{ i }} = vec2(s, t);
    return textureGrad(u_texture{{ i }}, vec2(s, t), gx, gy);
{% else %}
    // the +Z half left, the −Z half right; gradients through this half's formula, and
    // (s_h, t_h) kept half a texel of the level sampled inside the half: never mixed
    float h = d.z < 0.0 ? 1.0 : 0.0;
    float sg = 1.0 - 2.0 * h;
    float den = max(1.0 + sg * d.z, 1e-12);
    vec2 q = vec2(sg * d.x, d.y);
    vec2 st_h = 0.5 + 0.5 * q / den;
    vec2 gx = 0.5 * (vec2(sg * ddx.x, ddx.y) * den - q * (sg * ddx.z)) / (den * den);
    vec2 gy = 0.5 * (vec2(sg * ddy.x, ddy.y) * den - q * (sg * ddy.z)) / (den * den);
    vec2 size = vec2(textureSize(u_texture{{ i }}, 0));
    vec2 half_size = vec2(size.x * 0.5, size.y);
{% if layer.options.mipmapped %}
    float rho = max(length(gx * half_size), length(gy * half_size));
    float level = ceil(max(log2(max(rho, 1e-30)), 0.0));
    float margin = min(0.5 * exp2(level) / half_size.x, 0.5);
{% else %}
    float margin = 0.5 / half_size.x;
{% endif %}
    st_h.x = clamp(st_h.x, margin, 1.0 - margin);
    g_st{{ i }} = st_h;
    vec2 whole = vec2((st_h.x + h) * 0.5, st_h.y);
    return textureGrad(u_texture{{ i }}, whole, vec2(gx.x * 0.5, gx.y), vec2(gy.x * 0.5, gy.y));
{% endif %}
}
