// Projector math for layer {{ layer.index }}, in whichever stage computes it.
{% set i = layer.index %}uniform mat4 u_tm{{ i }};
{% if layer.sig[0] != "none" %}uniform mat3 u_pn{{ i }};
{% endif %}{% if layer.sig[0] == "normal" and layer.sig[1] == "perspective" %}uniform mat4 u_pv{{ i }};
{% endif %}vec4 projector_stq{{ i }}(vec3 p) {
    return u_tm{{ i }} * vec4(p, 1.0);
}
{% if layer.sig[0] != "none" %}// > 0 where the surface faces the projector (the shine-through test).
float projector_face{{ i }}(vec3 p, vec3 n_object) {
    vec3 n = safe_normalize(u_pn{{ i }} * n_object);
{% if layer.sig[0] == "normal" and layer.sig[1] == "perspective" %}    vec3 to_eye = safe_normalize(-(u_pv{{ i }} * vec4(p, 1.0)).xyz);
    return dot(n, to_eye);
{% else %}    return n.z;
{% endif %}}
{% endif %}
