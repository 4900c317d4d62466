//! What exactly ran: the environment block of every timing report (bench's results.json and
//! report.md, perf frames). Every field is filled or says `unknown: <why>`, so a reader can
//! tell a missing value from a forgotten one.

use serde::Serialize;

use crate::gpu::Device;

#[derive(Clone, Debug, Serialize)]
pub struct Environment {
    /// UTC, RFC 3339, when the block was taken (the run's start).
    pub date: String,
    pub device: DeviceEnv,
    pub loader_version: String,
    pub validation_layer: String,
    pub mesa_version: String,
    pub host: HostEnv,
    pub build: BuildEnv,
    /// The calibrated clock: the driver's bound on how far apart a GPU and a CPU sample are.
    pub clock_max_deviation_ns: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct DeviceEnv {
    pub name: String,
    pub vendor_id: String,
    pub device_id: String,
    pub driver_name: String,
    pub driver_info: String,
    /// The raw number, and decoded where the encoding is known (Mesa's: major.minor.patch).
    pub driver_version: String,
    pub api_version: String,
    pub pipeline_cache_uuid: String,
    pub timestamp_period_ns: f32,
    pub timestamp_valid_bits: u32,
}

#[derive(Clone, Debug, Serialize)]
pub struct HostEnv {
    pub cpu_model: String,
    pub cores: String,
    pub kernel: String,
    pub cpu_governor: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct BuildEnv {
    pub git_commit: String,
    /// Uncommitted changes to tracked files when build.rs last ran (a commit or checkout
    /// re-runs it; an edit alone does not).
    pub git_dirty: String,
    pub profile: String,
    pub rustc: String,
}

fn read_trimmed(path: &str) -> Result<String, String> {
    std::fs::read_to_string(path)
        .map(|s| s.trim().to_string())
        .map_err(|e| format!("unknown: {path}: {e}"))
}

/// Mesa's driverInfo reads "Mesa 22.3.6 (LLVM 15.0.6)": its version is the word after "Mesa".
fn mesa_version(driver_info: &str) -> String {
    let mut words = driver_info.split_whitespace();
    while let Some(w) = words.next() {
        if w == "Mesa" {
            if let Some(v) = words.next() {
                return v.to_string();
            }
        }
    }
    format!("unknown: not a Mesa driver (driverInfo {driver_info:?})")
}

impl Environment {
    pub fn of(device: &Device) -> Self {
        let info = &device.info;
        let is_mesa = info.driver_info.contains("Mesa");
        let v = info.driver_version;
        let driver_version = if is_mesa {
            format!(
                "{v} ({}.{}.{})",
                ash::vk::api_version_major(v),
                ash::vk::api_version_minor(v),
                ash::vk::api_version_patch(v)
            )
        } else {
            format!("{v} (vendor encoding, not decoded)")
        };
        let entry = &device.instance.entry;
        // SAFETY: a plain query on the loaded entry.
        let loader_version = match unsafe { entry.try_enumerate_instance_version() } {
            Ok(Some(v)) => format!(
                "{}.{}.{}",
                ash::vk::api_version_major(v),
                ash::vk::api_version_minor(v),
                ash::vk::api_version_patch(v)
            ),
            Ok(None) => "1.0 (the loader predates vkEnumerateInstanceVersion)".into(),
            Err(e) => format!("unknown: vkEnumerateInstanceVersion failed: {e}"),
        };
        // SAFETY: as above.
        let layers = unsafe { entry.enumerate_instance_layer_properties() }.unwrap_or_default();
        let validation_layer = layers
            .iter()
            .find(|l| l.layer_name_as_c_str().ok() == Some(crate::gpu::instance::VALIDATION_LAYER))
            .map(|l| {
                let s = l.spec_version;
                format!(
                    "VK_LAYER_KHRONOS_validation {}.{}.{} (implementation {}){}",
                    ash::vk::api_version_major(s),
                    ash::vk::api_version_minor(s),
                    ash::vk::api_version_patch(s),
                    l.implementation_version,
                    if device.instance.validation {
                        ", enabled"
                    } else {
                        ", installed, not enabled"
                    }
                )
            })
            .unwrap_or_else(|| "unknown: VK_LAYER_KHRONOS_validation is not installed".into());
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|c| {
                c.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, m)| m.trim().to_string())
            })
            .unwrap_or_else(|| "unknown: no model name in /proc/cpuinfo".into());
        let cores = std::thread::available_parallelism()
            .map(|n| n.to_string())
            .unwrap_or_else(|e| format!("unknown: {e}"));
        let kernel = read_trimmed("/proc/sys/kernel/osrelease").unwrap_or_else(|e| e);
        let cpu_governor = read_trimmed("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor")
            .unwrap_or_else(|e| format!("{e} (no cpufreq: a VM or a fixed clock)"));
        let clock_max_deviation_ns = match device.calibrate() {
            Some(c) => c.max_deviation_ns.to_string(),
            None => "unknown: the device has no VK_EXT_calibrated_timestamps".into(),
        };
        Self {
            date: utc_now(),
            device: DeviceEnv {
                name: info.name.clone(),
                vendor_id: format!("{:#06x}", info.vendor_id),
                device_id: format!("{:#06x}", info.device_id),
                driver_name: info.driver_name.clone(),
                driver_info: info.driver_info.clone(),
                driver_version,
                api_version: info.api_version.clone(),
                pipeline_cache_uuid: info.pipeline_cache_uuid.clone(),
                timestamp_period_ns: info.timestamp_period,
                timestamp_valid_bits: info.timestamp_valid_bits,
            },
            loader_version,
            validation_layer,
            mesa_version: mesa_version(&info.driver_info),
            host: HostEnv {
                cpu_model,
                cores,
                kernel,
                cpu_governor,
            },
            build: BuildEnv {
                git_commit: env!("TETRADISP_GIT_COMMIT").into(),
                git_dirty: env!("TETRADISP_GIT_DIRTY").into(),
                profile: if cfg!(debug_assertions) {
                    "debug"
                } else {
                    "release"
                }
                .into(),
                rustc: env!("TETRADISP_RUSTC").into(),
            },
            clock_max_deviation_ns,
        }
    }

    /// The block as Markdown lines (report.md).
    pub fn markdown(&self) -> String {
        let d = &self.device;
        let h = &self.host;
        let b = &self.build;
        format!(
            "## Environment\n\n\
             - date: {}\n\
             - device: {} (vendor {}, device {}), driver {} — {}, driver version {}, Vulkan {}, pipeline-cache UUID {}, timestampPeriod {} ns, {} valid bits\n\
             - loader {}; {}; Mesa {}\n\
             - host: {}, {} cores, kernel {}, governor {}\n\
             - build: commit {} (dirty: {}), {} profile, {}\n\
             - calibrated clock: max deviation {} ns\n",
            self.date,
            d.name,
            d.vendor_id,
            d.device_id,
            d.driver_name,
            d.driver_info,
            d.driver_version,
            d.api_version,
            d.pipeline_cache_uuid,
            d.timestamp_period_ns,
            d.timestamp_valid_bits,
            self.loader_version,
            self.validation_layer,
            self.mesa_version,
            h.cpu_model,
            h.cores,
            h.kernel,
            h.cpu_governor,
            b.git_commit,
            b.git_dirty,
            b.profile,
            b.rustc,
            self.clock_max_deviation_ns
        )
    }
}

/// UTC now as RFC 3339 (seconds), from the system clock.
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + (month <= 2) as i64;
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesa_versions_come_from_the_driver_info() {
        assert_eq!(mesa_version("Mesa 22.3.6 (LLVM 15.0.6)"), "22.3.6");
        assert!(mesa_version("535.104.05").starts_with("unknown"));
    }

    #[test]
    fn the_date_is_rfc3339_utc() {
        let d = utc_now();
        assert_eq!(d.len(), 20, "{d}");
        assert!(d.ends_with('Z') && d.as_bytes()[10] == b'T', "{d}");
        assert!(d.as_str() >= "2024-01-01", "{d}");
    }
}
