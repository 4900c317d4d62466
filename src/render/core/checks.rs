//! What the renderer core refuses, with the reason and the way out, before it builds or
//! draws anything for it.

use crate::gpu::{Device, GpuError};
use crate::render::FrameView;
use crate::scene::heightmap::HeightMap;

use super::resources::CoreResources;
use super::Shading;

/// A colour texture's screen derivatives need the neighbouring pixels' final hits, which a
/// lane of the ray cast does not have.
pub(super) fn check_shading(shading: Shading, color_texture: bool) -> crate::Result<()> {
    if shading == Shading::Forward && color_texture {
        return Err(crate::Error::input(
            "--shading forward shades each hit in the ray cast, where the colour texture's \
             screen derivatives are undefined (a lane of the pixel quad may have ended its \
             march): use --shading deferred or auto with a colour texture",
        ));
    }
    Ok(())
}

/// The exact intersection needs the cell pyramid, which very wide clamped maps lack, and the
/// affine mapping (it walks a straight line through texture space).
pub(super) fn check_exact(
    resources: &CoreResources,
    view: &FrameView,
    smooth: bool,
) -> Result<(), GpuError> {
    if view.samples != crate::scene::Samples::Exact {
        return Ok(());
    }
    if smooth {
        return Err(GpuError::Limit(
            "the exact intersection walks straight lines through texture space, which only \
             the affine mapping gives: use --mapping affine with --intersect exact"
                .into(),
        ));
    }
    match &resources.exact_unavailable {
        Some(why) => Err(GpuError::Limit(why.clone())),
        None => Ok(()),
    }
}

/// Refuses a height map whose textures (`scene::map_memory`) exceed the device's memory or
/// whose largest texture exceeds its largest allocation (each is one), with the figures.
pub(super) fn check_map_fits(
    device: &Device,
    heights: &HeightMap,
) -> crate::Result<crate::scene::map_memory::MapFootprint> {
    let map =
        crate::scene::map_memory::MapFootprint::new(heights.width, heights.height, heights.wrap, 2);
    device.check_budget(
        map.device_bytes(),
        &format!(
            "a {}×{} height map ({})",
            heights.width,
            heights.height,
            map.describe_device()
        ),
    )?;
    let (largest, bytes) = map.largest_device_image();
    if bytes > device.limits.max_allocation_bytes {
        return Err(GpuError::Limit(format!(
            "the {largest} texture of a {}×{} height map is {:.0} MB, more than this device's \
             largest allocation ({:.0} MB); use a smaller map",
            heights.width,
            heights.height,
            bytes as f64 / 1e6,
            device.limits.max_allocation_bytes as f64 / 1e6
        ))
        .into());
    }
    Ok(map)
}
