#version 460
// The fixture of tests/switches.rs: a fragment stage with one miss through END_FRAGMENT()
// and, with -DBYPASS, a second miss that bypasses it (a bare terminateInvocation, which
// --no-terminate cannot reach). Compiled offline, not by build.rs (see tests/data/README.md).
#extension GL_GOOGLE_include_directive : enable
#extension GL_EXT_terminate_invocation : require
#include "end_fragment.glsl"

layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 out_color;

void main() {
    if (v_uv.x < 0.25) {
        END_FRAGMENT();
    }
#ifdef BYPASS
    if (v_uv.y < 0.25) {
        terminateInvocation;
    }
#endif
    out_color = vec4(v_uv, 0.0, 1.0);
}
