{% set i = layer.index %}
{% set o = layer.options %}
uniform mat4 u_coord_matrix{{ i }};
void texgen{{ i }}(vec3 src, out vec2 st) {
{% if o.normal %}
    src = safe_normalize(src);
{% endif %}
    st = clamp((u_coord_matrix{{ i }} * vec4(src, 1.0)).xy, -COORD_MAX, COORD_MAX);
}
