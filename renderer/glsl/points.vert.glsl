#version 330 core
// One 2-pixel point per quad, at its centre (NDC): the re-shade's second pass shades the
// quads of more than four triangles alone (renderer/gl/coherence.py).
in vec2 in_quad;
void main() {
    gl_Position = vec4(in_quad, 0.0, 1.0);
}
