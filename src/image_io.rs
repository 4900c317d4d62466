//! PNG and PFM files (DESIGN §4: PFM little-endian, scale −1.0, bottom row first).

use std::io::{BufRead, Read, Write};
use std::path::Path;

use anyhow::{bail, Context};

/// Writes a one-channel PFM from rows given top first (the file stores bottom first).
pub fn write_pfm(path: &Path, width: u32, height: u32, top_first: &[f32]) -> anyhow::Result<()> {
    assert_eq!(top_first.len(), (width * height) as usize);
    let mut out = Vec::with_capacity(top_first.len() * 4 + 32);
    write!(out, "Pf\n{width} {height}\n-1.0\n")?;
    for row in (0..height as usize).rev() {
        for v in &top_first[row * width as usize..(row + 1) * width as usize] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(path, out).with_context(|| format!("writing {}", path.display()))
}

/// Reads a one-channel PFM; returns (width, height, values with row 0 at the top).
pub fn read_pfm(path: &Path) -> anyhow::Result<(u32, u32, Vec<f32>)> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut r = std::io::BufReader::new(file);
    let mut line = String::new();
    let mut next = |r: &mut std::io::BufReader<std::fs::File>| -> anyhow::Result<String> {
        line.clear();
        r.read_line(&mut line)?;
        Ok(line.trim().to_string())
    };
    let magic = next(&mut r)?;
    if magic != "Pf" {
        bail!(
            "{}: not a one-channel PFM (magic {magic:?}, expected \"Pf\")",
            path.display()
        );
    }
    let dims = next(&mut r)?;
    let mut it = dims.split_whitespace().map(str::parse::<u32>);
    let (Some(Ok(w)), Some(Ok(h))) = (it.next(), it.next()) else {
        bail!("{}: bad PFM size line {dims:?}", path.display());
    };
    let scale: f32 = next(&mut r)?
        .parse()
        .with_context(|| format!("{}: bad PFM scale", path.display()))?;
    let little = scale < 0.0;
    let mut bytes = Vec::new();
    r.read_to_end(&mut bytes)?;
    if bytes.len() != (w * h * 4) as usize {
        bail!(
            "{}: expected {} bytes of samples, found {}",
            path.display(),
            w * h * 4,
            bytes.len()
        );
    }
    let mut values = vec![0f32; (w * h) as usize];
    for (i, c) in bytes.chunks_exact(4).enumerate() {
        let a = [c[0], c[1], c[2], c[3]];
        let v = if little {
            f32::from_le_bytes(a)
        } else {
            f32::from_be_bytes(a)
        };
        let (row, col) = (i / w as usize, i % w as usize);
        values[(h as usize - 1 - row) * w as usize + col] = v;
    }
    Ok((w, h, values))
}

pub fn write_png(path: &Path, image: &image::RgbaImage) -> anyhow::Result<()> {
    image
        .save(path)
        .with_context(|| format!("writing {}", path.display()))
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
