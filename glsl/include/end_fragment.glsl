// How a fragment that writes nothing ends, in every fragment stage: END_FRAGMENT(), the
// only place that terminates an invocation. It terminates by default; --no-terminate
// (TERMINATE = false) demotes it to a helper instead, a driver-debugging switch. The demote
// is spelled `demote`, not `discard`: glslang 15 (shaderc-sys' source) emits `discard` as
// OpDemoteToHelperInvocation under SPIR-V 1.6, but Debian's glslang 12 emits
// OpTerminateInvocation, which would make the switch a no-op (DESIGN.md §5). A stage that
// uses it needs `#extension GL_EXT_terminate_invocation : require` and
// `#extension GL_EXT_demote_to_helper_invocation : require`. Included by raycast.glsl and
// baseline.glsl. It returns after either: llvmpipe keeps a terminated lane in the execution
// mask of the loops that follow (a 4×4 block whose every lane terminated at the top of the
// traversal still ran its walk: 1787 JIT instructions per invocation, 551 with the return,
// which takes the lane out; docs/lavapipe.md), so without it a block behind the nearest hit
// marched anyway. Only main() uses it.
#ifndef END_FRAGMENT_GLSL
#define END_FRAGMENT_GLSL

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
layout(constant_id = SPEC_TERMINATE) const bool TERMINATE = true;
#define END_FRAGMENT() { if (TERMINATE) { terminateInvocation; } else { demote; } return; }

#endif
