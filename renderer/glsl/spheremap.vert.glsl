// Sphere mapping from eye-space normals ({{ layer.sig[0] }} form). Vertex stage: (s, t) per
// vertex, interpolated; fragment stage: normal and position interpolated, (s, t) per pixel.
{% set i = layer.index %}{% if stage == "vertex" %}{% include "spheremap.fn.glsl" %}
out vec2 v_st{{ i }};
out float v_valid{{ i }};
void texgen{{ i }}() {
    vec3 stv = sphere_stv{{ i }}(in_normal, in_position);
    v_st{{ i }} = stv.xy;
    v_valid{{ i }} = stv.z;
}
{% else %}out vec3 v_n{{ i }};
out vec3 v_p{{ i }};
void texgen{{ i }}() {
    v_n{{ i }} = in_normal;
    v_p{{ i }} = in_position;
}
{% endif %}
