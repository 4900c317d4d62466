#version 460
layout(location = 0) out vec4 out_color;
void main() {
    out_color = vec4(0.9, 0.15, 0.1, 1.0);
}
