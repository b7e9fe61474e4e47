#version 330 core
// A depth pass (a projector's occlusion map): positions only.
in vec3 in_position;
uniform mat4 u_mvp;
void main() {
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
