#version 460
// The cost floor of a full-screen pass: a constant colour, nothing read. perf frames draws it
// in place of the resolve (same triangle, depth state and target) to state what the resolve
// costs over a plain pass.
layout(location = 0) out vec4 out_color;
layout(early_fragment_tests) in;

void main() {
    out_color = vec4(1.0, 0.0, 1.0, 1.0);
}
