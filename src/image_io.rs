//! PNG and PFM files (DESIGN §4: PFM little-endian, scale −1.0, bottom row first).

use std::io::Write;
use std::path::Path;

use crate::{Error, Result};

/// Writes a one-channel PFM from rows given top first (the file stores bottom first).
pub fn write_pfm(path: &Path, width: u32, height: u32, top_first: &[f32]) -> Result<()> {
    if top_first.len() != (width * height) as usize {
        return Err(Error::Runtime(format!(
            "{}: {} depth values for {width}×{height}",
            path.display(),
            top_first.len()
        )));
    }
    let mut out = Vec::with_capacity(top_first.len() * 4 + 32);
    let _ = write!(out, "Pf\n{width} {height}\n-1.0\n");
    for row in (0..height as usize).rev() {
        for v in &top_first[row * width as usize..(row + 1) * width as usize] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(path, out).map_err(|e| Error::file(path, format!("writing: {e}")))
}

/// Largest PFM this reader accepts (per side), as the renderer's own image limit.
const MAX_PFM_SIDE: u64 = 16384;

/// Reads a one-channel PFM; returns (width, height, values with row 0 at the top). Any
/// malformed input is an error that names the file; nothing here panics.
pub fn read_pfm(path: &Path) -> Result<(u32, u32, Vec<f32>)> {
    let bytes = crate::input::read(path, crate::input::Limit::Pfm)
        .map_err(|e| Error::file(path, format!("reading: {e}")))?;
    parse_pfm(&bytes).map_err(|m| Error::file(path, m))
}

/// The header is three whitespace-separated ASCII tokens ("Pf", "W H", scale) with one
/// whitespace byte after the scale, then W·H little- or big-endian f32 (scale < 0: little).
pub fn parse_pfm(bytes: &[u8]) -> std::result::Result<(u32, u32, Vec<f32>), String> {
    let mut pos = 0usize;
    let mut token = |what: &str| -> std::result::Result<String, String> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() && pos - start < 64 {
            pos += 1;
        }
        let t = &bytes[start..pos];
        if t.is_empty() {
            return Err(format!("not a PFM file: the header ends before its {what}"));
        }
        std::str::from_utf8(t)
            .map(str::to_string)
            .map_err(|_| format!("not a PFM file: its {what} is not text"))
    };
    if bytes.starts_with(b"\x89PNG") {
        return Err("a PNG image, not a PFM depth file (depth files come first; colour PNGs go after --images)".into());
    }
    let magic = token("magic")?;
    if magic != "Pf" {
        let hint = if magic == "PF" {
            "a three-channel PFM; depth files have one channel (\"Pf\")"
        } else {
            "expected the one-channel PFM magic \"Pf\""
        };
        return Err(format!(
            "not a one-channel PFM (starts with {magic:?}): {hint}"
        ));
    }
    let w: u64 = token("width")?
        .parse()
        .map_err(|_| "bad PFM width".to_string())?;
    let h: u64 = token("height")?
        .parse()
        .map_err(|_| "bad PFM height".to_string())?;
    if w == 0 || h == 0 || w > MAX_PFM_SIDE || h > MAX_PFM_SIDE {
        return Err(format!(
            "PFM size {w}×{h} must be within 1..={MAX_PFM_SIDE} per side"
        ));
    }
    let scale: f32 = token("scale")?
        .parse()
        .map_err(|_| "bad PFM scale".to_string())?;
    if !(scale.is_finite() && scale != 0.0) {
        return Err(format!("PFM scale {scale} must be finite and non-zero"));
    }
    let data = bytes.get(pos + 1..).unwrap_or(&[]);
    let expected = w * h * 4;
    if data.len() as u64 != expected {
        return Err(format!(
            "expected {expected} bytes of samples for {w}×{h}, found {}",
            data.len()
        ));
    }
    let (w, h) = (w as usize, h as usize);
    let little = scale < 0.0;
    let mut values = vec![0f32; w * h];
    for (i, c) in data.chunks_exact(4).enumerate() {
        let a = [c[0], c[1], c[2], c[3]];
        let v = if little {
            f32::from_le_bytes(a)
        } else {
            f32::from_be_bytes(a)
        };
        let (row, col) = (i / w, i % w);
        values[(h - 1 - row) * w + col] = v;
    }
    Ok((w as u32, h as u32, values))
}

pub fn write_png(path: &Path, image: &image::RgbaImage) -> Result<()> {
    image
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| Error::file(path, format!("writing PNG: {e}")))
}

#[cfg(test)]
mod tests {
    #[test]
    fn pfm_round_trip_keeps_orientation() {
        let dir = std::env::temp_dir().join(format!("tetradisp-pfm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.pfm");
        let v = vec![1.0, 2.0, 3.0, 4.0, 5.0, f32::INFINITY];
        super::write_pfm(&p, 3, 2, &v).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert!(bytes.starts_with(b"Pf\n3 2\n-1.0\n"));
        // Bottom row (4, 5, inf) comes first in the file.
        assert_eq!(&bytes[12..16], &4.0f32.to_le_bytes());
        let (w, h, back) = super::read_pfm(&p).unwrap();
        assert_eq!((w, h), (3, 2));
        assert_eq!(back, v);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
