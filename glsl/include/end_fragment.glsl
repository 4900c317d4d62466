// How a fragment that writes nothing ends, in every fragment stage: END_FRAGMENT(), the
// only place that terminates an invocation. It terminates by default; --no-terminate
// (TERMINATE = false) demotes it to a helper instead (`discard` under Vulkan 1.3), a
// driver-debugging switch. A stage that uses it needs
// `#extension GL_EXT_terminate_invocation : require`. Included by raycast.glsl and
// baseline.glsl.
#ifndef END_FRAGMENT_GLSL
#define END_FRAGMENT_GLSL

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
layout(constant_id = SPEC_TERMINATE) const bool TERMINATE = true;
#define END_FRAGMENT() { if (TERMINATE) { terminateInvocation; } else { discard; } }

#endif
