#version 330 core
// Depth only: the depth attachment is what the pass writes.
void main() {
}
