//! User-given input files, read whole and bounded. Only regular files are read: a FIFO would
//! block forever and a device file (`/dev/zero`) never ends, so both are refused before a
//! byte is read. A file is also refused when it is larger than its format's own limit allows
//! (`Limit`), so nothing reads until memory runs out.

use std::io::Read;
use std::path::Path;

/// The largest file each input format can hold, from the loaders' own limits.
#[derive(Clone, Copy, Debug)]
pub enum Limit {
    /// A scene file: tens of lines; 1 MiB is a generous bound.
    Scene,
    /// An OBJ: at most `scene::file::MAX_TRIANGLES` triangles, each at most three vertex, uv
    /// and normal lines and a face line of well under 512 bytes together.
    Obj,
    /// A PNG or JPEG: at most 16384² texels (`MAX_MAP_SIDE`) of 16-bit RGBA, 8 bytes each;
    /// deflate's stored blocks add under 1 %, so twice that bounds any valid file.
    Image,
    /// A depth PFM: a header of a few bytes and at most 16384² f32 values.
    Pfm,
}

impl Limit {
    pub fn bytes(self) -> u64 {
        let side = crate::scene::heightmap::MAX_MAP_SIDE as u64;
        match self {
            Limit::Scene => 1 << 20,
            Limit::Obj => crate::scene::file::MAX_TRIANGLES as u64 * 512,
            Limit::Image => 2 * side * side * 8,
            Limit::Pfm => 1024 + side * side * 4,
        }
    }
}

/// Reads `path` whole: a regular file of at most `limit` bytes, else a message that says why
/// (without the path: callers name it as they name their files).
pub fn read(path: &Path, limit: Limit) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a folder"
        } else {
            "not a regular file (a pipe, socket or device would block or never end)"
        };
        return Err(format!("is {what}"));
    }
    let max = limit.bytes();
    if meta.len() > max {
        return Err(format!(
            "is {} bytes, more than the {max} this format can hold",
            meta.len()
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    // `take` bounds the read even if the file grows (or was swapped) after the check.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > max {
        return Err(format!("grew past the {max} bytes this format can hold"));
    }
    Ok(bytes)
}

/// An image file read with [`read`] and decoded: the format from the extension, as
/// `image::open` picks it, else from the content.
pub fn read_image(path: &Path) -> Result<image::DynamicImage, String> {
    read_image_checked(path, |_, _, _| Ok(()))
}

/// [`read_image`], with `check` given the header's size and colour type before anything is
/// decoded: a map or texture too large is refused before its memory is taken.
pub fn read_image_checked(
    path: &Path,
    check: impl FnOnce(u32, u32, image::ColorType) -> Result<(), String>,
) -> Result<image::DynamicImage, String> {
    let bytes = read(path, Limit::Image)?;
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes));
    match image::ImageFormat::from_path(path) {
        Ok(format) => reader.set_format(format),
        Err(_) => reader = reader.with_guessed_format().map_err(|e| e.to_string())?,
    }
    decode_checked(reader, check)
}

/// Decodes after `check` has seen the header (shared with built-in assets).
pub fn decode_checked<R: std::io::BufRead + std::io::Seek>(
    reader: image::ImageReader<R>,
    check: impl FnOnce(u32, u32, image::ColorType) -> Result<(), String>,
) -> Result<image::DynamicImage, String> {
    use image::ImageDecoder;
    let decoder = reader.into_decoder().map_err(|e| e.to_string())?;
    let (w, h) = decoder.dimensions();
    check(w, h, decoder.color_type())?;
    image::DynamicImage::from_decoder(decoder).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A regular file is read; a folder, a device and a FIFO are refused at once (the FIFO
    /// has no writer: opening it would block).
    #[test]
    fn only_regular_files_are_read() {
        let dir = std::env::temp_dir().join(format!("tetradisp-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("s.toml");
        std::fs::write(&f, "a = 1\n").unwrap();
        assert_eq!(read(&f, Limit::Scene).unwrap(), b"a = 1\n");
        assert!(read(&dir, Limit::Scene).unwrap_err().contains("folder"));
        assert!(read(Path::new("/dev/zero"), Limit::Scene)
            .unwrap_err()
            .contains("not a regular file"));
        let fifo = dir.join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path; mkfifo only creates the node.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        assert!(read(&fifo, Limit::Scene)
            .unwrap_err()
            .contains("not a regular file"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A file over its format's limit is refused by its size, before it is read.
    #[test]
    fn oversized_files_are_refused() {
        let dir = std::env::temp_dir().join(format!("tetradisp-big-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("big.toml");
        std::fs::write(&f, vec![b'#'; Limit::Scene.bytes() as usize + 1]).unwrap();
        assert!(read(&f, Limit::Scene).unwrap_err().contains("more than"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
