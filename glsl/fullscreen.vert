#version 460
// One triangle that covers the viewport (vertices 0, 1, 2 → (−1,−1), (3,−1), (−1,3)).
void main() {
    vec2 p = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
