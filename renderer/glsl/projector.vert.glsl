// Projective texturing: (s, t, r, q) = B·P·L·M · p; divided by q per fragment.
uniform mat4 u_tm{{ layer.index }};
out vec4 v_stq{{ layer.index }};
{% if layer.sig[0] != "none" %}uniform mat3 u_pn{{ layer.index }};
out float v_face{{ layer.index }};
{% endif %}{% if layer.sig[0] == "normal" and layer.sig[1] == "perspective" %}uniform mat4 u_pv{{ layer.index }};
{% endif %}void texgen{{ layer.index }}() {
    v_stq{{ layer.index }} = u_tm{{ layer.index }} * vec4(in_position, 1.0);
{% if layer.sig[0] != "none" %}    vec3 n = safe_normalize(u_pn{{ layer.index }} * in_normal);
{% if layer.sig[0] == "normal" and layer.sig[1] == "perspective" %}    vec3 to_eye = safe_normalize(-(u_pv{{ layer.index }} * vec4(in_position, 1.0)).xyz);
    v_face{{ layer.index }} = dot(n, to_eye);
{% else %}    v_face{{ layer.index }} = n.z;
{% endif %}{% endif %}}
