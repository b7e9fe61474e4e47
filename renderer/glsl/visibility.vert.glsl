#version 330 core
// Visibility buffer for the reference renderer: which triangle covers each sample.
in vec3 in_position;
uniform mat4 u_mvp;
void main() {
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
