//! What a height map costs in memory, from its size alone, so that a map too large for the
//! host or the device is refused before it is decoded or uploaded, with the figures.
//!
//! Where the bytes go, per texel of a W×H map (a 4096² map has 16.8 M texels):
//! - host: the decoded file and its conversion to 16-bit grey (2 + 2 bytes for a 16-bit grey
//!   PNG, both transient), the f32 heights (4, kept), the shell bounds' min–max pyramid
//!   (8 × 4/3, transient), the gradients and the cell pyramid before their upload (8 and
//!   8 × (17/16)² × 4/3 at most, transient), and the exact reference's gradients (8, only
//!   where a command builds the reference);
//! - device: the gradients (RG32F, 8), the heights (R32F, 4) and the cell min–max pyramid
//!   (RG32F with its levels); textures are uploaded through a 16 MiB staging buffer.
//!
//! Before this accounting a 4096² map took 3.0 GB of RSS on lavapipe (device memory is host
//! memory there): the combined RGBA32F texture with a mip chain nothing sampled (358 MB), a
//! cell grid padded from 4097 to 8192 a side (716 MB), and a staging copy of each as large as
//! the texture. Now it takes 0.77 GB.

use crate::scene::cell_pyramid::Grid;
use crate::scene::heightmap::Wrap;

/// Bytes by what holds them, host and device.
#[derive(Clone, Debug)]
pub struct MapFootprint {
    pub width: u32,
    pub height: u32,
    pub host: Vec<(&'static str, u64)>,
    pub device: Vec<(&'static str, u64)>,
}

fn megabytes(b: u64) -> String {
    match b {
        0..1_000 => format!("{b} B"),
        1_000..1_000_000 => format!("{:.0} kB", b as f64 / 1e3),
        _ => format!("{:.0} MB", b as f64 / 1e6),
    }
}

impl MapFootprint {
    /// `decoded_bytes_per_texel`: what the decoder produces per texel (2 for 16-bit grey).
    pub fn new(width: u32, height: u32, wrap: Wrap, decoded_bytes_per_texel: u64) -> Self {
        let texels = width as u64 * height as u64;
        // No grid: the exact intersection is unavailable and one node stands in.
        let cells = Grid::for_map(width, height, wrap).map_or(8, |g| g.bytes());
        Self {
            width,
            height,
            host: vec![
                ("decoded file", texels * decoded_bytes_per_texel),
                (
                    "its 16-bit conversion",
                    texels * decoded_bytes_per_texel.max(2),
                ),
                ("heights", texels * 4),
                ("shell bounds' min-max pyramid", texels * 8 * 4 / 3),
                ("gradients before upload", texels * 8),
                ("cell pyramid before upload", cells),
                ("exact reference's gradients", texels * 8),
            ],
            device: vec![
                ("gradients", texels * 8),
                ("height", texels * 4),
                ("cell min-max pyramid", cells),
            ],
        }
    }

    pub fn host_bytes(&self) -> u64 {
        self.host.iter().map(|h| h.1).sum()
    }

    pub fn device_bytes(&self) -> u64 {
        self.device.iter().map(|d| d.1).sum()
    }

    /// The largest single device image (each is one allocation).
    pub fn largest_device_image(&self) -> (&'static str, u64) {
        self.device
            .iter()
            .copied()
            .max_by_key(|d| d.1)
            .unwrap_or(("nothing", 0))
    }

    fn list(items: &[(&'static str, u64)]) -> String {
        items
            .iter()
            .map(|(what, b)| format!("{what} {}", megabytes(*b)))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Refuses a map whose host memory (a sum of what may coexist: an upper bound) exceeds
    /// `available` bytes, with the breakdown.
    pub fn check_host(&self, available: u64) -> Result<(), String> {
        let need = self.host_bytes();
        if need > available {
            return Err(format!(
                "a {}×{} height map needs up to {} of host memory ({}), more than the {} \
                 available; use a smaller map",
                self.width,
                self.height,
                megabytes(need),
                Self::list(&self.host),
                megabytes(available)
            ));
        }
        Ok(())
    }

    /// The device part of the breakdown, for the device's own check.
    pub fn describe_device(&self) -> String {
        Self::list(&self.device)
    }
}

/// The host's available memory (`MemAvailable` of /proc/meminfo), where the system says;
/// `TETRADISP_HOST_MEMORY=BYTES` plays a smaller host (as `TETRADISP_DEVICE_MEMORY` plays a
/// smaller device), so the checks can be studied and tested on any machine.
pub fn host_available_bytes() -> Option<u64> {
    let played = std::env::var("TETRADISP_HOST_MEMORY")
        .ok()
        .and_then(|v| v.parse::<u64>().ok());
    let real = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|info| {
            let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
            let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kb * 1024)
        });
    match (real, played) {
        (Some(r), Some(p)) => Some(r.min(p)),
        (r, p) => r.or(p),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The device figures of a 4096² clamped map are the textures' sizes: RG32F gradients
    /// (134.2 MB), R32F heights (67.1 MB) and the cell grid of 4097 cells padded to 4352
    /// (nodes of 256 cells; 151.5 MB at level 0, 202 MB with its 9 levels).
    #[test]
    fn a_4096_map_costs_what_its_textures_hold() {
        let f = MapFootprint::new(4096, 4096, Wrap::Clamp, 2);
        let texels = 4096u64 * 4096;
        assert_eq!(f.device[0].1, texels * 8);
        assert_eq!(f.device[1].1, texels * 4);
        let grid = Grid::for_map(4096, 4096, Wrap::Clamp).unwrap();
        assert_eq!((grid.width, grid.height, grid.levels), (4352, 4352, 9));
        assert_eq!(
            f.largest_device_image(),
            ("cell min-max pyramid", grid.bytes())
        );
        assert_eq!(f.device_bytes(), texels * 12 + grid.bytes());
        // The old layout: RGBA32F with a full mip chain, R32F, and the grid padded to 8192².
        let old = texels * 16 * 4 / 3 + texels * 4 + 8192 * 8192 * 8 * 4 / 3;
        assert!(f.device_bytes() * 2 < old, "{}", f.describe_device());
    }

    /// A map over the available memory is refused with the breakdown; one under it passes.
    #[test]
    fn the_host_check_names_the_figures() {
        let f = MapFootprint::new(8192, 8192, Wrap::Clamp, 2);
        let e = f.check_host(1_000_000_000).unwrap_err();
        assert!(
            e.contains("8192×8192") && e.contains("heights 268 MB"),
            "{e}"
        );
        assert!(f.check_host(f.host_bytes()).is_ok());
    }
}
