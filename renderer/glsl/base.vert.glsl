#version 330 core
// Vertex program assembled from the layers a scene uses (renderer/gl/programs.py).
// Per layer: inputs{i}() reads the attributes; where texgen runs per vertex, texgen{i}()
// computes the outputs here and they are the varyings, otherwise the inputs are.
in vec3 in_position;
{% if "normal" in attributes %}
in vec3 in_normal;
{% endif %}
{% if "uv" in attributes %}
in vec2 in_uv;
{% endif %}
{% if not bake %}
uniform mat4 u_mvp;
{% endif %}
{% include "common.glsl" %}
{% for layer in layers %}

// ---- layer {{ layer.index }}: {{ layer.effect }}, texgen per {{ layer.stage }}
{% include "effects/" ~ layer.effect ~ ".vert.glsl" %}
{% if layer.stage == "vertex" %}
{% include "effects/" ~ layer.effect ~ ".fn.glsl" %}
{% endif %}
{% for v in layer.varyings %}
out {{ v.type }} {{ layer.varying(v) }};
{% endfor %}
{% endfor %}

void main() {
{% if bake %}
    gl_Position = vec4(in_uv * 2.0 - 1.0, 0.0, 1.0);  // a bake: the triangle at its uvs
{% else %}
    gl_Position = u_mvp * vec4(in_position, 1.0);
{% endif %}
{% include "vertex_layers.glsl" %}
}
