//! Shared test harness: every Vulkan test runs with validation on, and any message fails it;
//! a failed image comparison leaves its actual, expected and difference images under
//! target/tmp/test-failures/ (`save_color_failure`, `save_depth_failure`) and names them.
#![allow(dead_code)]

use std::sync::{Arc, Mutex, MutexGuard};

use tetradisp::gpu::{Device, DeviceOptions, InstanceOptions, MessageLog};
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::FrameView;
use tetradisp::render::{RenderOptions, ShellRenderer};
use tetradisp::scene::heightmap::HeightMap;
use tetradisp::scene::{Scene, SceneDesc};

pub mod sphere;

/// lavapipe spawns its rasteriser threads per device and the machine has 2 cores; running
/// Vulkan tests one at a time keeps them from starving each other.
static GPU_LOCK: Mutex<()> = Mutex::new(());

pub struct GpuTest {
    pub device: Arc<Device>,
    pub log: Arc<MessageLog>,
    _guard: MutexGuard<'static, ()>,
}

/// A validated device. Panics (fails the test) when there is none: "no device" is never a pass.
pub fn gpu() -> GpuTest {
    let guard = GPU_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let options = DeviceOptions {
        instance: InstanceOptions {
            validation: true,
            modes: Vec::new(),
            echo_messages: true,
            surface_extensions: Vec::new(),
        },
        device_index: None,
        switches: Default::default(),
        swapchain: false,
    };
    let device = match Device::new(&options) {
        Ok(d) => d,
        Err(e) => panic!("no Vulkan device for the tests: {e}"),
    };
    let log = device.instance.log.clone();
    GpuTest {
        device,
        log,
        _guard: guard,
    }
}

impl GpuTest {
    /// Drops the device (so leak reports at vkDestroyDevice are collected) and asserts that
    /// the validation layer said nothing.
    pub fn finish(self) {
        let GpuTest {
            device,
            log,
            _guard,
        } = self;
        assert_eq!(
            Arc::strong_count(&device),
            1,
            "something still holds the device"
        );
        drop(device);
        let messages = log.messages();
        assert!(
            messages.is_empty(),
            "{} validation messages:\n{}",
            messages.len(),
            messages
                .iter()
                .map(|m| m.to_string())
                .collect::<Vec<_>>()
                .join("\n")
        );
    }

    /// For leak tests: destroys the raw device although objects are still alive, never runs
    /// the Rust owner's teardown (it would destroy the device twice), releases the test lock,
    /// and returns what the layer said.
    pub fn destroy_device_leaking(self) -> Vec<tetradisp::gpu::DebugMessage> {
        let GpuTest {
            device,
            log,
            _guard,
        } = self;
        // SAFETY: the test owns the device and nothing else uses it; destroying it with live
        // children is the deliberate leak the layer must report.
        unsafe {
            let _ = device.raw.device_wait_idle();
            device.raw.destroy_device(None);
        }
        std::mem::forget(device);
        log.take()
    }
}

/// One frame of the default method (the device's default options) from `view`: its
/// depth, view-axis distance per pixel, +inf where nothing was hit.
pub fn render_depth(t: &GpuTest, scene: &Scene, view: &FrameView) -> Vec<f32> {
    let mut fl = FrameLoop::new(&t.device, view.width, view.height).unwrap();
    let mut r = ShellRenderer::for_scene(
        &t.device,
        &fl,
        scene,
        RenderOptions::for_device(&t.device),
        false,
    )
    .unwrap()
    .expect("the scene has displacement");
    fl.render_one(&mut r, view).unwrap().depth
}

/// A scene from a TOML string (the tests' inline scene files).
pub fn scene(toml: &str) -> Scene {
    SceneDesc::from_toml(toml, "test")
        .unwrap()
        .build("test", std::path::Path::new("."))
        .unwrap()
}

/// Where a failed image comparison leaves its images: `target/tmp/test-failures/<name>/`
/// (Cargo's CARGO_TARGET_TMPDIR for integration tests). `name` is the test's name and case
/// (`/` makes sub-folders); anything but ASCII letters, digits, `-`, `_` and `/` becomes `_`.
pub fn failure_dir(name: &str) -> std::path::PathBuf {
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_/".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let mut dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("test-failures");
    for part in clean.split('/').filter(|p| !p.is_empty()) {
        dir.push(part);
    }
    dir
}

/// The paths written (or why not), as the tail of an assertion message.
fn failure_note(dir: &std::path::Path, written: Vec<Result<std::path::PathBuf, String>>) -> String {
    let lines: Vec<String> = written
        .into_iter()
        .map(|w| match w {
            Ok(p) => format!("  {}", p.display()),
            Err(e) => format!("  (not written: {e})"),
        })
        .collect();
    format!(
        "\nactual, expected and difference images in {}:\n{}",
        dir.display(),
        lines.join("\n")
    )
}

fn save_png<P: image::PixelWithColorType>(
    dir: &std::path::Path,
    file: &str,
    img: &image::ImageBuffer<P, Vec<P::Subpixel>>,
) -> Result<std::path::PathBuf, String>
where
    [P::Subpixel]: image::EncodableLayout,
{
    let path = dir.join(file);
    img.save_with_format(&path, image::ImageFormat::Png)
        .map(|_| path.clone())
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// On a failed colour comparison: writes `actual.png`, `expected.png` and `difference.png`
/// (|Δ| per RGB channel, magenta where only one of them is covered, i.e. alpha differs) under
/// [`failure_dir`] and returns their paths for the assertion message. Never panics (a failure
/// to write is reported in the message), so it can stand in the message of the assertion it
/// documents: `assert!` evaluates its message only when it fails, e.g.
/// `assert!(err <= t, "… {}", common::save_color_failure("test/case", &actual, &expected))`.
pub fn save_color_failure(
    name: &str,
    actual: &image::RgbaImage,
    expected: &image::RgbaImage,
) -> String {
    let dir = failure_dir(name);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        return format!("\n(failure images not written: {}: {e})", dir.display());
    }
    let mut written = vec![
        save_png(&dir, "actual.png", actual),
        save_png(&dir, "expected.png", expected),
    ];
    if actual.dimensions() == expected.dimensions() {
        let diff = image::RgbaImage::from_fn(actual.width(), actual.height(), |x, y| {
            let (a, e) = (actual.get_pixel(x, y), expected.get_pixel(x, y));
            if (a[3] > 0) != (e[3] > 0) {
                image::Rgba([255, 0, 255, 255])
            } else {
                image::Rgba([
                    a[0].abs_diff(e[0]),
                    a[1].abs_diff(e[1]),
                    a[2].abs_diff(e[2]),
                    255,
                ])
            }
        });
        written.push(save_png(&dir, "difference.png", &diff));
    } else {
        written.push(Err(format!(
            "difference: sizes differ, {:?} actual vs {:?} expected",
            actual.dimensions(),
            expected.dimensions()
        )));
    }
    failure_note(&dir, written)
}

/// On a failed depth comparison (`width`·`height` depths, row 0 at the top, +inf where
/// nothing was hit; NaN in `expected` where it says nothing): writes `actual.pfm`,
/// `expected.pfm` and `difference.pfm` (|Δ| where both hit, +inf where only one does, 0 where
/// neither, NaN where `expected` is NaN) with `tetradisp::image_io::write_pfm`, and PNGs of
/// each for a quick look (depth as grey over the two images' common range, nearer brighter,
/// background black; the difference as `reference::metrics::depth_error_image`'s magma
/// scaled to its largest |Δ|, magenta where coverage differs, grey where `expected` is NaN),
/// under [`failure_dir`]; returns the paths for the assertion message. Never panics; use it
/// in the message of the assertion (see [`save_color_failure`]).
pub fn save_depth_failure(
    name: &str,
    width: u32,
    height: u32,
    actual: &[f32],
    expected: &[f32],
) -> String {
    let dir = failure_dir(name);
    let n = (width * height) as usize;
    if actual.len() != n || expected.len() != n {
        return format!(
            "\n(failure images not written: {} actual and {} expected depths for {width}×{height})",
            actual.len(),
            expected.len()
        );
    }
    if let Err(e) = std::fs::create_dir_all(&dir) {
        return format!("\n(failure images not written: {}: {e})", dir.display());
    }
    let pfm = |file: &str, data: &[f32]| {
        let path = dir.join(file);
        tetradisp::image_io::write_pfm(&path, width, height, data)
            .map(|_| path.clone())
            .map_err(|e| e.to_string())
    };
    let difference: Vec<f32> = actual
        .iter()
        .zip(expected)
        .map(|(&a, &e)| match (a.is_finite(), e.is_finite()) {
            _ if e.is_nan() || a.is_nan() => f32::NAN,
            (true, true) => (a - e).abs(),
            (false, false) => 0.0,
            _ => f32::INFINITY,
        })
        .collect();
    let finite = actual
        .iter()
        .chain(expected)
        .copied()
        .filter(|d| d.is_finite());
    let (lo, hi) = finite.fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), d| {
        (l.min(d), h.max(d))
    });
    let grey = |data: &[f32]| {
        image::RgbImage::from_fn(width, height, |x, y| {
            let d = data[(y * width + x) as usize];
            if d.is_nan() {
                image::Rgb([255, 0, 255])
            } else if !d.is_finite() {
                image::Rgb([0, 0, 0])
            } else {
                let t = if hi > lo { (d - lo) / (hi - lo) } else { 0.0 };
                let v = (255.0 - 200.0 * t).round() as u8;
                image::Rgb([v, v, v])
            }
        })
    };
    let max = difference
        .iter()
        .copied()
        .filter(|d| d.is_finite())
        .fold(0.0f32, f32::max);
    let mut diff_png =
        tetradisp::reference::metrics::depth_error_image(expected, actual, width, height, max);
    for (i, e) in expected.iter().enumerate() {
        if e.is_nan() {
            let (x, y) = (i as u32 % width, i as u32 / width);
            diff_png.put_pixel(x, y, image::Rgb([64, 64, 64]));
        }
    }
    let written = vec![
        pfm("actual.pfm", actual),
        pfm("expected.pfm", expected),
        pfm("difference.pfm", &difference),
        save_png(&dir, "actual.png", &grey(actual)),
        save_png(&dir, "expected.png", &grey(expected)),
        save_png(&dir, "difference.png", &diff_png),
    ];
    format!(
        "{} (largest |Δ| where both hit: {max:.3e})",
        failure_note(&dir, written)
    )
}

/// The tetradisp binary cargo built for this test run.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_tetradisp")
}

/// An empty folder of this name under cargo's target/tmp.
pub fn fresh_dir(name: &str) -> std::path::PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `cmd` and asserts it exits 2 (a user error); returns its stderr.
pub fn refused(cmd: &mut std::process::Command) -> String {
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{cmd:?}: {stderr}");
    stderr
}

/// Runs `cmd` and asserts it succeeds.
pub fn runs(cmd: &mut std::process::Command) {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The longest tetrahedron edge of `shell` (over `Shell::edges`): a segment through a
/// tetrahedron is no longer, so it bounds the depth spacing of a march's samples.
pub fn longest_tetrahedron_edge(shell: &tetradisp::shell::Shell) -> f64 {
    shell
        .edges()
        .iter()
        .map(|&[a, b]| {
            (shell.vertices[a as usize].position - shell.vertices[b as usize].position).length()
        })
        .fold(0.0f32, f32::max) as f64
}

/// A preset at size² with the paper's fixed N = 4 (the instruments' counts are bounded by it).
pub fn fixed_n_preset(name: &str, size: u32) -> Scene {
    let mut sc = tetradisp::scene::presets::scene(name).unwrap();
    sc.desc.render.width = size;
    sc.desc.render.height = size;
    sc.desc.render.samples = tetradisp::scene::Samples::Fixed(4);
    sc
}

/// The projected tetrahedra (the paper's method, `tetra`) with the device's default options:
/// the method whose frame has every pass (upload and draw per tetrahedron), which the tests of
/// passes, labels and per-tetrahedron counts need.
pub fn tetra_renderer(t: &GpuTest, fl: &FrameLoop, scene: &Scene) -> ShellRenderer {
    ShellRenderer::for_scene(
        &t.device,
        fl,
        scene,
        RenderOptions::for_device(&t.device).with_method(tetradisp::render::MethodId::Tetra),
        false,
    )
    .unwrap()
    .expect("the scene has displacement")
}

/// A deterministic bumpy map: hashed texel values over a sine ridge, so neighbouring texels
/// differ by up to ~0.1 (relief in every cell, no flat tetrahedra).
pub fn bumpy(w: u32, h: u32, wrap: tetradisp::scene::heightmap::Wrap) -> HeightMap {
    let hash = |i: u32, j: u32| {
        let x =
            (i.wrapping_mul(73_856_093) ^ j.wrapping_mul(19_349_663)).wrapping_mul(2_654_435_761);
        (x >> 8) as f32 / (1u32 << 24) as f32
    };
    HeightMap::from_fn(w, h, wrap, |u, v| {
        let (i, j) = ((u * w as f32) as u32, (v * h as f32) as u32);
        0.2 + 0.3 * (u * 5.0).sin().abs() + 0.1 * hash(i, j)
    })
}

/// Views around `view`'s target at its eye distance: `azimuths` evenly spaced from `phase`
/// radians, at each of `elevations` (degrees above the plane through the target).
pub fn orbit(view: &FrameView, elevations: &[f32], azimuths: usize, phase: f32) -> Vec<FrameView> {
    let target = glam::Vec3::from(view.camera.target);
    let dist = (glam::Vec3::from(view.camera.eye) - target).length();
    let mut out = Vec::new();
    for &elevation in elevations {
        for k in 0..azimuths {
            let az = std::f32::consts::TAU * k as f32 / azimuths as f32 + phase;
            let (sin, cos) = elevation.to_radians().sin_cos();
            let dir = glam::Quat::from_rotation_y(az) * glam::Vec3::new(0.0, sin, cos);
            let mut v = *view;
            v.camera.eye = (target + dir * dist).into();
            out.push(v);
        }
    }
    out
}

/// A 2×2 plane of 4×4 quads displaced by `map` at scale `s`, seen from `camera` (a TOML
/// `[camera]` table) at `size`².
pub fn plane(map: HeightMap, s: f32, camera: &str, size: u32) -> Scene {
    let mut sc = scene(&format!(
        "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 4\n[displacement]\n\
         procedural = \"constant\"\nscale = {s}\n{camera}[render]\nwidth = {size}\nheight = {size}\n"
    ));
    sc.heights = Some(map);
    sc
}

/// A GPU depth image against the exact reference of `scene` from `view` (the renderer's own
/// shell: empty tetrahedra dropped with its entry tolerance): p99 and mean |Δdepth| over s
/// where both hit, and the pixels covered in one image only away from the reference's
/// silhouettes (a pixel whose eight neighbours the reference covers alike).
pub struct ExactComparison {
    pub p99_over_s: f64,
    pub mean_over_s: f64,
    pub interior_mismatch: usize,
    pub hit_both: usize,
    pub size: (u32, u32),
    pub gpu: Vec<f32>,
    pub exact: Vec<f32>,
}

impl ExactComparison {
    pub fn new(scene: &Scene, view: &FrameView, gpu: Vec<f32>) -> Self {
        let shell = tetradisp::shell::Shell::for_scene(scene, Some(view.entry_tolerance)).unwrap();
        let exact = tetradisp::reference::exact::ExactReference::new(
            &shell,
            scene.heights.as_ref().unwrap(),
            None,
        )
        .render(view)
        .depth;
        let e = tetradisp::reference::metrics::depth_error(&exact, &gpu, view.width);
        let (w, h) = (view.width as i64, view.height as i64);
        let covered = |x: i64, y: i64| exact[(y * w + x) as usize].is_finite();
        let mut interior_mismatch = 0;
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let c = covered(x, y);
                let edge = (-1..=1).any(|dy| (-1..=1).any(|dx| covered(x + dx, y + dy) != c));
                if !edge && c != gpu[(y * w + x) as usize].is_finite() {
                    interior_mismatch += 1;
                }
            }
        }
        let s = scene.scale().abs() as f64;
        Self {
            p99_over_s: e.p99 / s,
            mean_over_s: e.mean / s,
            interior_mismatch,
            hit_both: e.hit_both,
            size: (view.width, view.height),
            gpu,
            exact,
        }
    }

    /// Leaves the failure images under `name` and says where.
    pub fn save(&self, name: &str) -> String {
        save_depth_failure(name, self.size.0, self.size.1, &self.gpu, &self.exact)
    }

    /// Within `bound`·s at p99 with the same interior coverage, over more than 200 pixels
    /// (grazing views of the test planes cover a few hundred; fewer would check little).
    pub fn assert_within(&self, name: &str, bound: f64) {
        eprintln!(
            "{name}: p99 {:.2e}·s mean {:.2e}·s, {} interior coverage mismatches over {} hits",
            self.p99_over_s, self.mean_over_s, self.interior_mismatch, self.hit_both
        );
        assert!(
            self.hit_both > 200,
            "{name}: only {} pixels hit",
            self.hit_both
        );
        assert!(
            self.p99_over_s <= bound,
            "{name}: p99 {:.3e}·s above {bound}·s{}",
            self.p99_over_s,
            self.save(name)
        );
        assert_eq!(
            self.interior_mismatch,
            0,
            "{name}: coverage differs away from silhouettes{}",
            self.save(name)
        );
    }
}
