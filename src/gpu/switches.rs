//! Driver-debugging switches in one place (`--no-conservative-depth`,
//! `--early-fragment-tests`, `--no-terminate` on the command line): each changes only how the
//! driver may run the ray-cast shader, so a user can bisect a driver difference. They are
//! device options, so every renderer made on the device honours them, and every frame report
//! names the ones that are on.

/// Driver-debugging switches of the ray cast (`--no-conservative-depth`,
/// `--early-fragment-tests`, `--no-terminate`): each changes only how the driver may run the
/// shader, so a user can bisect a driver difference; the default is all off.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct DriverSwitches {
    /// Drop the shader's `layout(depth_less)` (conservative depth: the hit is never nearer
    /// than the front face).
    pub no_conservative_depth: bool,
    /// Force early fragment tests. Diagnostic only: the depth test then uses the front face's
    /// depth and the written hit depth is ignored, so the image is no longer the surface.
    pub early_fragment_tests: bool,
    /// Misses demote to helpers (`demote`) instead of terminating.
    pub no_terminate: bool,
}

impl DriverSwitches {
    /// The switches that are on, by their flag names (for the frame report).
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.no_conservative_depth {
            v.push("no-conservative-depth");
        }
        if self.early_fragment_tests {
            v.push("early-fragment-tests");
        }
        if self.no_terminate {
            v.push("no-terminate");
        }
        v
    }

    /// (modes removed, modes added) of the fragment shader.
    pub fn fragment_modes(&self) -> (Vec<u32>, Vec<u32>) {
        use crate::gpu::spirv::execution_mode as m;
        let mut remove = Vec::new();
        let mut add = Vec::new();
        if self.no_conservative_depth {
            remove.extend([m::DEPTH_GREATER, m::DEPTH_LESS, m::DEPTH_UNCHANGED]);
        }
        if self.early_fragment_tests {
            add.push(m::EARLY_FRAGMENT_TESTS);
        }
        (remove, add)
    }
}
