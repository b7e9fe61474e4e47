#version 330 core
// A full-screen triangle from gl_VertexID (no attributes) at NDC depth {{ depth }}: the
// re-shade's pass tests it against the classify pass's depth (renderer/gl/coherence.py).
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    gl_Position = vec4(p * 2.0 - 1.0, {{ depth }}, 1.0);
}
