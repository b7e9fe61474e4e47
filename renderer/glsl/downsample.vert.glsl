#version 330 core
// A full-screen triangle from gl_VertexID (no attributes): the supersampling resolve, the
// visibility buffer's classify pass and the re-shade (renderer/gl/coherence.py).
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
