//! Where scene files find their data: `@assets/NAME` names a file shipped in the binary,
//! anything else a path relative to the scene file.

use std::path::{Path, PathBuf};

use crate::scene::heightmap::{Channel, HeightMap, Wrap};

/// Files shipped in the binary, addressed as `@assets/NAME` in scene files.
pub const BUILTIN_ASSETS: &[(&str, &[u8])] = &[
    (
        "jacksboro_dem_16bit.png",
        include_bytes!("../../assets/jacksboro_dem_16bit.png"),
    ),
    (
        "head_cyberware_paul_cyl_16bit.png",
        include_bytes!("../../assets/head_cyberware_paul_cyl_16bit.png"),
    ),
    (
        "earth_etopo5_1024x512_16bit.png",
        include_bytes!("../../assets/earth_etopo5_1024x512_16bit.png"),
    ),
    (
        "bluemarble_1024x512.png",
        include_bytes!("../../assets/bluemarble_1024x512.png"),
    ),
    (
        "torus_coarse.obj",
        include_bytes!("../../assets/torus_coarse.obj"),
    ),
];

pub(crate) fn resolve(name: &str, base: &Path) -> Result<Result<&'static [u8], PathBuf>, String> {
    if let Some(asset) = name.strip_prefix("@assets/") {
        return BUILTIN_ASSETS
            .iter()
            .find(|(n, _)| *n == asset)
            .map(|(_, b)| Ok(*b))
            .ok_or_else(|| format!("no built-in asset {asset:?}"));
    }
    Ok(Err(base.join(name)))
}

/// A colour texture: at most `MAX_MAP_SIDE` a side, checked from the header (the device's
/// own limit would name neither the file nor the key).
pub(crate) fn load_image(name: &str, base: &Path) -> Result<image::DynamicImage, String> {
    let check = |w: u32, h: u32, _| {
        let max = crate::scene::heightmap::MAX_MAP_SIDE;
        if w > max || h > max {
            return Err(format!(
                "the image is {w}×{h}; a colour texture may be at most {max} per side (the GPU texture's limit on most devices)"
            ));
        }
        Ok(())
    };
    match resolve(name, base)? {
        Ok(bytes) => {
            let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
                .with_guessed_format()
                .map_err(|e| format!("{name}: {e}"))?;
            crate::input::decode_checked(reader, check).map_err(|e| format!("{name}: {e}"))
        }
        Err(path) => crate::input::read_image_checked(&path, check)
            .map_err(|e| format!("{}: {e}", path.display())),
    }
}

pub(crate) fn load_height_map(
    name: &str,
    base: &Path,
    channel: Option<Channel>,
) -> Result<HeightMap, String> {
    match resolve(name, base)? {
        Ok(bytes) => {
            // Built-in assets are decoded through a temporary file-free path.
            let img = image::load_from_memory(bytes).map_err(|e| format!("{name}: {e}"))?;
            HeightMap::from_image(&img, channel, Wrap::Clamp).map_err(|m| format!("{name}: {m}"))
        }
        Err(path) => HeightMap::load_png(&path, channel, Wrap::Clamp).map_err(|e| e.to_string()),
    }
}
