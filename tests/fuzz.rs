//! Fuzzing of every parser: scene TOML, OBJ, PNG height maps and PFM depth files, each
//! started from valid inputs and mutated by proptest (bytes flipped, inserted, deleted,
//! truncated, chunks repeated). Whatever comes in: no panic, and either a value or an error
//! that names the file and is a user error (exit code 2). A few mutated scene files also go
//! through the `tetradisp` binary, which must exit with 0 or 2, never crash.

use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::Command;

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use tetradisp::scene::heightmap::{HeightMap, Wrap};
use tetradisp::scene::{load_scene, obj, presets};

/// Cases per parser (the closing note of issue 9 gives the count and the time).
const CASES: u32 = 2000;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("tetradisp-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[derive(Clone, Debug)]
enum Op {
    Flip(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    Truncate(usize),
    Repeat(usize, usize),
    /// Replace the number at or after a position by an extreme value (reaches the semantic
    /// checks of text formats, which random bytes rarely do).
    Number(usize, usize),
}

const EXTREMES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "1e30",
    "1e-30",
    "65536",
    "-0.0",
    "4294967296",
    "1e400",
    "7",
];

fn ops() -> impl Strategy<Value = Vec<Op>> {
    let op = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Op::Flip(p, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Op::Insert(p, b)),
        any::<usize>().prop_map(Op::Delete),
        any::<usize>().prop_map(Op::Truncate),
        (any::<usize>(), 1usize..64).prop_map(|(p, n)| Op::Repeat(p, n)),
        (any::<usize>(), any::<usize>()).prop_map(|(p, k)| Op::Number(p, k)),
        (any::<usize>(), any::<usize>()).prop_map(|(p, k)| Op::Number(p, k)),
    ];
    proptest::collection::vec(op, 1..6)
}

fn mutate(seed: &[u8], ops: &[Op]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for op in ops {
        let n = b.len().max(1);
        match *op {
            Op::Flip(p, x) if !b.is_empty() => b[p % n] ^= x.max(1),
            Op::Insert(p, x) => b.insert(p % (b.len() + 1), x),
            Op::Delete(p) if !b.is_empty() => {
                b.remove(p % n);
            }
            Op::Truncate(p) => b.truncate(p % (b.len() + 1)),
            Op::Repeat(p, len) if !b.is_empty() => {
                let start = p % n;
                let chunk: Vec<u8> = b[start..(start + len).min(b.len())].to_vec();
                b.splice(start..start, chunk);
            }
            Op::Number(p, k) => {
                let is_num = |c: u8| c.is_ascii_digit() || c == b'.' || c == b'-' || c == b'e';
                if let Some(start) = (p % n..b.len()).find(|&i| b[i].is_ascii_digit()) {
                    let start = (0..=start)
                        .rev()
                        .take_while(|&i| is_num(b[i]))
                        .last()
                        .unwrap_or(start);
                    let end = (start..b.len()).find(|&i| !is_num(b[i])).unwrap_or(b.len());
                    b.splice(start..end, EXTREMES[k % EXTREMES.len()].bytes());
                }
            }
            _ => {}
        }
    }
    b
}

/// Writes `bytes` to `name` in the fuzz folder and runs `parse` on it: it must not panic,
/// and an error must name the file.
static OK: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
static ERR: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

fn check_file<T, E: std::fmt::Display>(
    name: &str,
    bytes: &[u8],
    parse: impl FnOnce(&Path) -> Result<T, E>,
) -> Result<(), TestCaseError> {
    let path = dir().join(name);
    std::fs::write(&path, bytes).unwrap();
    let shown = path.display().to_string();
    let r = catch_unwind(AssertUnwindSafe(|| parse(&path)))
        .map_err(|_| TestCaseError::fail(format!("panic parsing {shown}")))?;
    match r {
        Ok(_) => OK.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.contains(&shown), "error does not name the file: {msg}");
            ERR.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        }
    };
    if std::env::var("FUZZ_REPORT").is_ok() {
        eprintln!(
            "{name}: ok {} err {}",
            OK.load(std::sync::atomic::Ordering::Relaxed),
            ERR.load(std::sync::atomic::Ordering::Relaxed)
        );
    }
    Ok(())
}

fn scene_seeds() -> Vec<Vec<u8>> {
    let mut v: Vec<Vec<u8>> = presets::PRESETS
        .iter()
        .filter_map(|(n, _)| presets::lookup(n).ok())
        .map(|d| d.to_toml().into_bytes())
        .collect();
    v.push(
        b"[mesh]\nkind = \"obj\"\npath = \"seed.obj\"\n[displacement]\nprocedural = \"sine\"\nresolution = 32\nscale = 0.1\n[camera]\neye = [1.0, 2.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n[texture]\nmap = \"@assets/bluemarble_1024x512.png\"\nuv_scale = [2.0, 1.0]\n"
            .to_vec(),
    );
    v
}

const OBJ_SEED: &[u8] = b"# a quad\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 1 0\nf 1/1/1 4/4/1 3/3/1\nf 1/1/1 3/3/1 2/2/1\no second\nv 0 1 0\nv 1 1 0\nv 0 1 1\nvt 0 0\nvt 1 0\nvt 0 1\nf 5/5 7/7 6/6\n";

fn png_seeds() -> Vec<Vec<u8>> {
    let grey = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(9, 7, |x, y| {
        image::Luma([(x * 7000 + y * 900) as u16])
    });
    let rgb = image::RgbImage::from_fn(5, 6, |x, y| image::Rgb([x as u8 * 40, y as u8 * 30, 7]));
    let mut out = Vec::new();
    for img in [
        image::DynamicImage::ImageLuma16(grey),
        image::DynamicImage::ImageRgb8(rgb),
    ] {
        let mut bytes = Cursor::new(Vec::new());
        img.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
        out.push(bytes.into_inner());
    }
    out
}

fn pfm_seed() -> Vec<u8> {
    let mut b = b"Pf\n3 2\n-1.0\n".to_vec();
    for v in [1.0f32, 2.5, f32::INFINITY, 0.25, 3.0, 4.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn scene_files_never_panic(seed in 0usize..6, ops in ops()) {
        std::fs::write(dir().join("seed.obj"), OBJ_SEED).unwrap();
        let seeds = scene_seeds();
        let bytes = mutate(&seeds[seed % seeds.len()], &ops);
        check_file("scene.toml", &bytes, load_scene)?;
    }

    #[test]
    fn obj_files_never_panic(ops in ops()) {
        let bytes = mutate(OBJ_SEED, &ops);
        check_file("mesh.obj", &bytes, |p| {
            obj::load_obj(p).map(|mut m| {
                // What the scene does with a loaded mesh must not panic either.
                let _ = m.validate(true);
                m
            })
        })?;
    }

    #[test]
    fn png_height_maps_never_panic(seed in 0usize..2, ops in ops(), channel in 0usize..3) {
        let seeds = png_seeds();
        let bytes = mutate(&seeds[seed], &ops);
        let channel = [None, Some(tetradisp::scene::heightmap::Channel::R), Some(tetradisp::scene::heightmap::Channel::A)][channel];
        check_file("heights.png", &bytes, |p| {
            HeightMap::load_png(p, channel, Wrap::Clamp).map(|m| {
                // The loaded map must be usable: bounds need its pyramid and gradients.
                let _ = m.min_max_pyramid().bilinear_bounds(0.0, 1.0, 0.0, 1.0);
                m.sobel_gradients().len()
            })
        })?;
    }

    #[test]
    fn pfm_files_never_panic(ops in ops()) {
        let bytes = mutate(&pfm_seed(), &ops);
        check_file("depth.pfm", &bytes, tetradisp::image_io::read_pfm)?;
    }
}

/// The binary on mutated scene files: exit 0 (it was still valid) or 2 with the file named,
/// never a crash or exit 1.
#[test]
fn the_command_exits_2_on_mutated_scene_files() {
    let seeds = scene_seeds();
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let d = dir().join("cli");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("seed.obj"), OBJ_SEED).unwrap();
    let mut refused = 0;
    for k in 0..24 {
        let ops = ops().new_tree(&mut runner).unwrap().current();
        let path = d.join(format!("scene{k}.toml"));
        std::fs::write(&path, mutate(&seeds[k % seeds.len()], &ops)).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_tetradisp"))
            .args(["shell", "--scene"])
            .arg(&path)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        match out.status.code() {
            Some(0) => {}
            Some(2) => {
                refused += 1;
                assert!(
                    stderr.contains(&path.display().to_string()),
                    "exit 2 without naming the file: {stderr}"
                );
            }
            other => panic!("{}: exit {other:?}: {stderr}", path.display()),
        }
    }
    assert!(
        refused > 0,
        "no mutation was refused: the mutations are too weak"
    );
    let _ = std::fs::remove_dir_all(&d);
}
