{% set i = layer.index %}
{% set o = layer.options %}
uniform mat3 u_env_normal{{ i }};  // object normals → the environment's frame
uniform vec3 u_env_forward{{ i }};  // the camera's forward axis there: where no vector is
{% if o.reflection %}
uniform mat4 u_env_to_eye{{ i }};  // centred object → world − eye, turned into that frame
{% endif %}
// The direction in the environment's frame, and whether the normal is not zero. A zero normal
// reflects nothing (the view vector; with ``normal``, the forward axis); a point at the eye
// has the forward axis as its view vector.
void texgen{{ i }}(vec3 n_object{% if o.reflection %}, vec3 p{% endif %}, out vec3 dir, out float valid) {
    vec3 n = safe_normalize(u_env_normal{{ i }} * n_object);
    valid = dot(n, n) > 0.5 ? 1.0 : 0.0;
{% if o.reflection %}
    vec3 v = safe_normalize((u_env_to_eye{{ i }} * vec4(p, 1.0)).xyz);
    if (dot(v, v) < 0.5) v = u_env_forward{{ i }};
    dir = v - 2.0 * n * dot(n, v);
{% else %}
    dir = valid > 0.5 ? n : u_env_forward{{ i }};
{% endif %}
}
