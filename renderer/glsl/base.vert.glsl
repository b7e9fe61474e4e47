#version 330 core
// Vertex program assembled from the layers a scene uses (renderer/gl/programs.py).
in vec3 in_position;
{% if "normal" in attributes %}in vec3 in_normal;
{% endif %}{% if "uv" in attributes %}in vec2 in_uv;
{% endif %}
uniform mat4 u_mvp;
{% include "common.glsl" %}
{% for layer in layers %}
// ---- layer {{ layer.index }}: {{ layer.effect }}
{% include layer.snippet ~ ".vert.glsl" %}
{% endfor %}
void main() {
    gl_Position = u_mvp * vec4(in_position, 1.0);
{% for layer in layers %}    texgen{{ layer.index }}();
{% endfor %}}
