#version 330 core
// Box filter: each output pixel is the mean of its k × k rendered pixels.
uniform sampler2D u_src;
uniform int u_k;
out vec4 f_color;
void main() {
    ivec2 base = ivec2(gl_FragCoord.xy) * u_k;
    vec4 sum = vec4(0.0);
    for (int y = 0; y < u_k; ++y) {
        for (int x = 0; x < u_k; ++x) {
            sum += texelFetch(u_src, base + ivec2(x, y), 0);
        }
    }
    f_color = sum / float(u_k * u_k);
}
