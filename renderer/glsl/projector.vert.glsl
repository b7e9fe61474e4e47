// Projective texturing: (s, t, r, q) = B·P·L·M · p, divided by q per fragment (or per vertex,
// the affine artifact). Fragment stage: p and n interpolated, everything per pixel.
{% set i = layer.index %}{% set face = layer.sig[0] != "none" %}{% if stage == "vertex" or divide == "vertex" %}{% include "projector.fn.glsl" %}
{% if divide == "vertex" %}out vec2 v_st{{ i }};
out float v_ok{{ i }};
out float v_rq{{ i }};
{% else %}out vec4 v_stq{{ i }};
{% endif %}{% if face %}out float v_face{{ i }};
{% endif %}void texgen{{ i }}() {
    vec4 stq = projector_stq{{ i }}(in_position);
{% if divide == "vertex" %}    v_st{{ i }} = stq.xy / max(stq.w, EPS_Q);
    v_ok{{ i }} = stq.w > EPS_Q ? 1.0 : 0.0;
    v_rq{{ i }} = stq.z / max(stq.w, EPS_Q);
{% else %}    v_stq{{ i }} = stq;
{% endif %}{% if face %}    v_face{{ i }} = projector_face{{ i }}(in_position, in_normal);
{% endif %}}
{% else %}out vec3 v_p{{ i }};
{% if face %}out vec3 v_n{{ i }};
{% endif %}void texgen{{ i }}() {
    v_p{{ i }} = in_position;
{% if face %}    v_n{{ i }} = in_normal;
{% endif %}}
{% endif %}
