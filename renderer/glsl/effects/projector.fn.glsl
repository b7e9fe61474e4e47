{% set i = layer.index %}
{% set o = layer.options %}
uniform mat4 u_texture_matrix{{ i }};
{% if o.face %}
uniform mat3 u_projector_normal{{ i }};
{% endif %}
{% if o.view %}
uniform mat4 u_projector_view{{ i }};
{% endif %}
{% if o.face %}
// > 0 where the surface faces the projector (the shine-through test).
float projector_face{{ i }}(vec3 p, vec3 n_object) {
    vec3 n = safe_normalize(u_projector_normal{{ i }} * n_object);
{% if o.to_eye %}
    vec3 to_eye = safe_normalize(-(u_projector_view{{ i }} * vec4(p, 1.0)).xyz);
    return dot(n, to_eye);
{% else %}
    return n.z;
{% endif %}
}
{% endif %}
void texgen{{ i }}(vec3 p{% if o.face %}, vec3 n{% endif %},
{%- if o.divide == "vertex" %} out vec2 st, out float ok, out float rq
{%- else %} out vec4 stq{% endif %}{% if o.face %}, out float face{% endif %}
{%- if o.falloff != "none" %}, out float dist{% endif %}) {
{% if o.divide == "vertex" %}
    vec4 h = u_texture_matrix{{ i }} * vec4(p, 1.0);
    st = h.xy / max(h.w, EPS_Q);
    ok = h.w > EPS_Q ? 1.0 : 0.0;
    rq = h.z / max(h.w, EPS_Q);
{% else %}
    stq = u_texture_matrix{{ i }} * vec4(p, 1.0);
{% endif %}
{% if o.face %}
    face = projector_face{{ i }}(p, n);
{% endif %}
{% if o.falloff != "none" %}
    vec3 pv = (u_projector_view{{ i }} * vec4(p, 1.0)).xyz;
    dist = {% if o.projection == "orthographic" %}-pv.z{% else %}length(pv){% endif %};
{% endif %}
}
