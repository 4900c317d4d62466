// How a fragment that writes nothing ends, in every fragment stage: END_FRAGMENT(), the
// only place that terminates an invocation. It terminates by default; --no-terminate
// (TERMINATE = false) demotes it to a helper instead, a driver-debugging switch. The demote
// is spelled `demote`, not `discard`: glslang 15 (shaderc-sys' source) emits `discard` as
// OpDemoteToHelperInvocation under SPIR-V 1.6, but Debian's glslang 12 emits
// OpTerminateInvocation, which would make the switch a no-op (DESIGN.md §5). A stage that
// uses it needs `#extension GL_EXT_terminate_invocation : require` and
// `#extension GL_EXT_demote_to_helper_invocation : require`. Included by raycast.glsl and
// baseline.glsl.
#ifndef END_FRAGMENT_GLSL
#define END_FRAGMENT_GLSL

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
layout(constant_id = SPEC_TERMINATE) const bool TERMINATE = true;
#define END_FRAGMENT() { if (TERMINATE) { terminateInvocation; } else { demote; } }

#endif
