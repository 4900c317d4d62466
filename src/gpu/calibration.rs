//! GPU ticks on the CPU's clock: VK_EXT_calibrated_timestamps samples the device's timestamp
//! counter and CLOCK_MONOTONIC together (with the driver's bound on how far apart the two
//! samples are), so a GPU scope's begin and end can be placed on the trace's CPU timeline.

use ash::vk;

use crate::gpu::Device;

/// One calibration: the device's counter and CLOCK_MONOTONIC sampled together.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Calibration {
    pub gpu_ticks: u64,
    pub cpu_ns: u64,
    /// The driver's maxDeviation: how far apart the two samples may be, ns.
    pub max_deviation_ns: u64,
}

impl Calibration {
    /// CPU-clock ns of a GPU timestamp, by the calibration's offset (timestamps are `period`
    /// ns per tick; `mask` keeps the valid bits for counters that wrap).
    pub fn cpu_ns_of(&self, ticks: u64, period_ns: f64, mask: u64) -> u64 {
        // Signed: a timestamp of this frame may lie before or after the calibration point.
        let dt = ((ticks.wrapping_sub(self.gpu_ticks) & mask) as i64)
            .wrapping_shl(64 - mask.count_ones())
            .wrapping_shr(64 - mask.count_ones());
        (self.cpu_ns as i128 + (dt as f64 * period_ns).round() as i128).max(0) as u64
    }

    /// GPU→CPU offset in ns (for drift between calibrations).
    pub fn offset_ns(&self, period_ns: f64) -> i128 {
        self.cpu_ns as i128 - (self.gpu_ticks as f64 * period_ns).round() as i128
    }
}

/// Whether a device can calibrate: the extension, with both time domains this project uses.
pub fn supported(
    instance: &crate::gpu::instance::Instance,
    physical: vk::PhysicalDevice,
    extensions: &[vk::ExtensionProperties],
) -> bool {
    let name = ash::ext::calibrated_timestamps::NAME;
    if !extensions
        .iter()
        .any(|e| e.extension_name_as_c_str().ok() == Some(name))
    {
        return false;
    }
    let ext = ash::ext::calibrated_timestamps::Instance::new(&instance.entry, &instance.raw);
    // SAFETY: a query on a physical device of this instance that offers the extension.
    let domains =
        unsafe { ext.get_physical_device_calibrateable_time_domains(physical) }.unwrap_or_default();
    domains.contains(&vk::TimeDomainEXT::DEVICE)
        && domains.contains(&vk::TimeDomainEXT::CLOCK_MONOTONIC)
}

impl Device {
    /// Samples the device counter and CLOCK_MONOTONIC together; `None` without the
    /// extension (callers then state their approximation).
    pub fn calibrate(&self) -> Option<Calibration> {
        let ext = self.calibrated_timestamps.as_ref()?;
        let infos = [
            vk::CalibratedTimestampInfoEXT::default().time_domain(vk::TimeDomainEXT::DEVICE),
            vk::CalibratedTimestampInfoEXT::default()
                .time_domain(vk::TimeDomainEXT::CLOCK_MONOTONIC),
        ];
        // SAFETY: the extension was enabled at device creation with both domains offered.
        let (t, dev) = unsafe { ext.get_calibrated_timestamps(&infos) }.ok()?;
        Some(Calibration {
            gpu_ticks: t[0],
            cpu_ns: t[1],
            max_deviation_ns: dev,
        })
    }
}

/// GPU scopes' ticks on the CPU clock: by the frame's calibration, else (a stated
/// approximation) with the frame's first timestamp placed at the submit time. `period` (ns
/// a tick) and `mask` (the timestamps' valid bits) are the timer's.
pub fn align_to_cpu_clock(
    ticks: &[[u64; 2]],
    calibration: Option<Calibration>,
    submit_ns: u64,
    (period, mask): (f64, u64),
) -> Vec<[u64; 2]> {
    let anchor = calibration.or_else(|| {
        ticks.first().map(|t| Calibration {
            gpu_ticks: t[0],
            cpu_ns: submit_ns,
            max_deviation_ns: 0,
        })
    });
    let Some(c) = anchor else { return Vec::new() };
    ticks
        .iter()
        .map(|t| {
            [
                c.cpu_ns_of(t[0], period, mask),
                c.cpu_ns_of(t[1], period, mask),
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_before_and_after_the_calibration_map_both_ways() {
        let c = Calibration {
            gpu_ticks: 1_000,
            cpu_ns: 5_000_000,
            max_deviation_ns: 0,
        };
        assert_eq!(c.cpu_ns_of(1_500, 2.0, u64::MAX), 5_001_000);
        assert_eq!(c.cpu_ns_of(500, 2.0, u64::MAX), 4_999_000);
        // A 32-bit counter that wrapped between the calibration and the timestamp.
        let w = Calibration {
            gpu_ticks: 0xffff_fff0,
            cpu_ns: 1_000,
            max_deviation_ns: 0,
        };
        assert_eq!(w.cpu_ns_of(0x10, 1.0, 0xffff_ffff), 1_032);
        assert_eq!(w.cpu_ns_of(0xffff_ffe0, 1.0, 0xffff_ffff), 984);
    }
}
