#version 330 core
layout(location = 0) out uint f_id;  // triangle index + 1; 0 = background
void main() {
    f_id = uint(gl_PrimitiveID) + 1u;
}
