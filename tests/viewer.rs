//! The viewer under Xvfb (started here, on a free display; a machine without Xvfb fails
//! this test, it does not skip), lavapipe presenting through X11, validation on with
//! synchronisation validation. A script orbits, toggles the wireframe, raises N, switches
//! through every method of the table, resizes the window to 1×1 and back, minimises and
//! restores, switches the mapping, the shell and the scale there and back (each rebuilds the
//! shell; the printed view carries the result), hides the HUD and takes a screenshot. Then:
//! - the screenshot equals `render` of the view the viewer printed, bit for bit: both are
//!   `FrameLoop::render_one` of the same renderer core, options and camera bits;
//! - the X server's own root window (`xwd -root`) shows the screenshot's pixels where the
//!   window is: the frame is blitted 1:1 (NEAREST) from the sRGB offscreen target into an
//!   sRGB swapchain image, so the bytes are unchanged; the bound is exact, and the same
//!   capture against the preset's unorbited view is the negative control;
//! - nothing was drawn while minimised.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const W: u32 = 200;
const H: u32 = 160;

mod common;

use common::{bin, fresh_dir};

/// An Xvfb of its own, killed on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Self {
        // Tests of this binary run in parallel: each takes its own numbers.
        static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let base = 100
            + (std::process::id() % 200) * 8
            + NEXT.fetch_add(4, std::sync::atomic::Ordering::SeqCst);
        for n in base..base + 50 {
            if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
                || Path::new(&format!("/tmp/.X{n}-lock")).exists()
            {
                continue;
            }
            let mut child = Command::new("Xvfb")
                .arg(format!(":{n}"))
                .args(["-screen", "0", "640x480x24", "-nolisten", "tcp"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("Xvfb: install it with tools/setup (Debian: xvfb)");
            let socket = format!("/tmp/.X11-unix/X{n}");
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_secs(10) {
                if child.try_wait().unwrap().is_some() {
                    break; // lost the display to another server: try the next number
                }
                if Path::new(&socket).exists() {
                    return Self {
                        child,
                        display: format!(":{n}"),
                    };
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            if child.wait().is_ok_and(|s| s.code().is_some()) {
                continue;
            }
            panic!("Xvfb :{n} did not open {socket} within 10 s");
        }
        panic!("no free X display between :{base} and :{}", base + 50);
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The pixels at the window's place of an `xwd -root` dump (32-bit TrueColor, as Xvfb's
/// depth-24 screen writes it), as RGB.
fn root_window_rgb(display: &str, w: u32, h: u32) -> Vec<[u8; 3]> {
    let out = Command::new("xwd")
        .args(["-root", "-silent", "-display", display])
        .output()
        .expect("xwd: install it with tools/setup (Debian: x11-apps)");
    assert!(
        out.status.success(),
        "xwd: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let d = out.stdout;
    let word = |i: usize| u32::from_be_bytes(d[4 * i..4 * i + 4].try_into().unwrap());
    let (header, byte_order, bpp, bpl) = (word(0), word(7), word(11), word(12));
    let (rm, gm, bm, ncolors) = (word(14), word(15), word(16), word(19));
    assert_eq!(
        bpp, 32,
        "an xwd dump of a depth-24 screen has 32-bit pixels"
    );
    assert_eq!((rm, gm, bm), (0xff0000, 0xff00, 0xff), "TrueColor masks");
    let data = &d[(header + ncolors * 12) as usize..];
    let mut px = Vec::with_capacity((w * h) as usize);
    for y in 0..h as usize {
        for x in 0..w as usize {
            let at = y * bpl as usize + x * 4;
            let b: [u8; 4] = data[at..at + 4].try_into().unwrap();
            let v = if byte_order == 0 {
                u32::from_le_bytes(b)
            } else {
                u32::from_be_bytes(b)
            };
            px.push([(v >> 16) as u8, (v >> 8) as u8, v as u8]);
        }
    }
    px
}

/// Runs `view ARGS --script SCRIPT --screenshot SHOT` (validation on) and captures the root
/// window's `size` pixels once the screenshot exists; asserts the run succeeded without a
/// validation message and returns the capture, its stdout and its stderr. The script must leave the view alone
/// after its `o` key and quit much later: the window then shows that frame until it exits.
fn view_until_screenshot(
    x: &Xvfb,
    dir: &Path,
    args: &[&str],
    script: &Path,
    shot: &Path,
    (w, h): (u32, u32),
) -> (Vec<[u8; 3]>, String, String) {
    let mut viewer = Command::new(bin())
        .current_dir(dir)
        .env("DISPLAY", &x.display)
        .args(["--validate", "view"])
        .args(args)
        .arg("--script")
        .arg(script)
        .arg("--screenshot")
        .arg(shot)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !shot.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(240),
            "no screenshot after 240 s"
        );
        if let Some(status) = viewer.try_wait().unwrap() {
            let out = viewer.wait_with_output().unwrap();
            panic!(
                "the viewer exited ({status}) before its screenshot: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // A few frames later: the heat map shows the counts of the frame before it.
    std::thread::sleep(Duration::from_millis(300));
    let root = root_window_rgb(&x.display, w, h);
    let out = viewer.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "view failed: {stderr}");
    assert!(!stderr.contains("vulkan:"), "validation messages: {stderr}");
    (
        root,
        String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr,
    )
}

fn rgb(png: &Path) -> Vec<[u8; 3]> {
    image::open(png)
        .unwrap_or_else(|e| panic!("{}: {e}", png.display()))
        .to_rgb8()
        .pixels()
        .map(|p| p.0)
        .collect()
}

/// Runs `view --preset crater --size 64x64 --script script.txt EXTRA` (validation on) in
/// `dir` to its end, `script` written there first.
fn view_crater_64(x: &Xvfb, dir: &Path, script: &str, extra: &[&str]) -> std::process::Output {
    std::fs::write(dir.join("script.txt"), script).unwrap();
    Command::new(bin())
        .current_dir(dir)
        .env("DISPLAY", &x.display)
        .args([
            "--validate",
            "view",
            "--preset",
            "crater",
            "--size",
            "64x64",
        ])
        .args(["--script", "script.txt"])
        .args(extra)
        .output()
        .unwrap()
}

/// The last view the viewer printed (between its marker lines).
fn printed_view(stdout: &str) -> String {
    let start = stdout
        .rfind("# view begin")
        .expect("the viewer printed a view");
    let body = &stdout[start..];
    let body = &body[body.find('\n').unwrap() + 1..];
    body[..body.find("# view end").expect("the view's end marker")].to_string()
}

#[test]
fn the_viewer_shows_the_frame_render_writes() {
    let x = Xvfb::start();
    let dir = fresh_dir("viewer");
    // Ticks are loop iterations (frames while not minimised). Every method of the table is
    // eight `m` presses from tetra back to tetra.
    let mut script = String::from("2 drag 60 -15\n4 wheel 1\n6 key l\n8 key ]\n10 key ]\n");
    for k in 0..8 {
        script += &format!("{} key m\n", 12 + 2 * k);
    }
    script +=
        "30 resize 1 1\n34 resize 200 160\n40 minimise\n50 restore\n51 key g\n52 key g\n53 key t\n54 key t\n55 key =\n56 key -\n57 key h\n58 key o\n400 quit\n";
    let script_path = dir.join("script.txt");
    std::fs::write(&script_path, &script).unwrap();
    let shot = dir.join("shot.png");
    let (root, stdout, stderr) = view_until_screenshot(
        &x,
        &dir,
        &["--preset", "crater", "--size", &format!("{W}x{H}")],
        &script_path,
        &shot,
        (W, H),
    );
    assert!(
        stderr.contains(", 0 frames drawn while minimised"),
        "a minimised window drew: {stderr}"
    );

    // The screenshot against render of the printed view (the wireframe on; the printed file
    // carries the samples the two `]` set: N = 6).
    let scene = dir.join("printed.toml");
    std::fs::write(&scene, printed_view(&stdout)).unwrap();
    let r = Command::new(bin())
        .current_dir(&dir)
        .args([
            "--validate",
            "render",
            "--scene",
            "printed.toml",
            "--wireframe",
        ])
        .args(["-o", "render.png", "--depth-out", "render.pfm"])
        .output()
        .unwrap();
    assert!(
        r.status.success(),
        "render: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    let shot_rgb = rgb(&shot);
    assert_eq!(
        shot_rgb,
        rgb(&dir.join("render.png")),
        "screenshot ≠ render of the printed view"
    );
    let (_, _, a) = tetradisp::image_io::read_pfm(&dir.join("shot.pfm")).unwrap();
    let (_, _, b) = tetradisp::image_io::read_pfm(&dir.join("render.pfm")).unwrap();
    assert_eq!(
        a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        "depth differs"
    );
    assert!(
        a.iter().filter(|d| d.is_finite()).count() > 5000,
        "the view sees the surface"
    );

    // What the X server shows is the screenshot.
    let differing = root.iter().zip(&shot_rgb).filter(|(p, q)| p != q).count();
    assert_eq!(
        differing, 0,
        "{differing} pixels of the window differ from the screenshot"
    );
    // Negative control: the preset's own view (before the orbit) is not what it shows.
    let r = Command::new(bin())
        .current_dir(&dir)
        .args(["render", "--preset", "crater", "--wireframe"])
        .args(["--size", &format!("{W}x{H}"), "-o", "unorbited.png"])
        .output()
        .unwrap();
    assert!(r.status.success());
    let other = rgb(&dir.join("unorbited.png"));
    let differing = root.iter().zip(&other).filter(|(p, q)| p != q).count();
    assert!(
        differing > 1000,
        "the root capture matches another view too ({differing} px differ)"
    );
}

/// Without an X server the viewer exits 2 and says how to run it.
#[test]
fn the_viewer_without_a_display_says_so() {
    let out = Command::new(bin())
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .args(["view", "--frames", "1"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("xvfb-run"), "{stderr}");
}

/// Live reload: a broken edit of the scene file keeps the last good scene and says why (the
/// file and the key); a good edit is loaded and drawn. Read from the viewer's stderr while
/// it runs; the viewer is stopped once both have been seen.
#[test]
fn an_edited_scene_file_is_reloaded_and_a_broken_edit_is_kept_out() {
    use std::io::BufRead;
    let x = Xvfb::start();
    let dir = fresh_dir("viewer-reload");
    let dump = Command::new(bin())
        .args([
            "render",
            "--preset",
            "crater",
            "--size",
            "48x48",
            "--dump-scene",
        ])
        .output()
        .unwrap();
    assert!(dump.status.success());
    let good = String::from_utf8(dump.stdout).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, &good).unwrap();
    std::fs::write(dir.join("script.txt"), "100000 quit\n").unwrap();
    let mut viewer = Command::new(bin())
        .current_dir(&dir)
        .env("DISPLAY", &x.display)
        .args([
            "--validate",
            "view",
            "--scene",
            "scene.toml",
            "--script",
            "script.txt",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    let stderr = viewer.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(|l| l.ok())
        {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut seen = Vec::new();
    let wait_for = |what: &str, seen: &mut Vec<String>| -> String {
        let t0 = Instant::now();
        loop {
            let left = Duration::from_secs(120).saturating_sub(t0.elapsed());
            match rx.recv_timeout(left) {
                Ok(l) => {
                    seen.push(l.clone());
                    if l.contains(what) {
                        return l;
                    }
                }
                Err(_) => panic!("no {what:?} on the viewer's stderr: {seen:#?}"),
            }
        }
    };
    wait_for("view: scene on", &mut seen);
    // mtimes have a coarse granularity on some file systems: make each edit newer.
    std::thread::sleep(Duration::from_millis(1100));
    std::fs::write(
        &scene,
        good.replace("scale = ", "scale = \"not a number\" #"),
    )
    .unwrap();
    let failed = wait_for("reload failed", &mut seen);
    assert!(
        failed.contains("scene.toml"),
        "the message names the file: {failed}"
    );
    std::thread::sleep(Duration::from_millis(1100));
    assert!(good.contains("samples = \"auto\""), "{good}");
    std::fs::write(&scene, good.replace("samples = \"auto\"", "samples = 7")).unwrap();
    wait_for("view: reloaded scene", &mut seen);
    let _ = viewer.kill();
    let _ = viewer.wait();
    let all = seen.join("\n");
    assert!(!all.contains("vulkan:"), "validation messages: {all}");
}

/// Camera paths: keyframes recorded by a script run (`k`, `--record-path`) replay as the
/// same views. `render --camera-path … --path-time t` at each keyframe's time (what
/// `bench --camera-path` samples through the same `CameraPath`) gives the depth of the
/// screenshot taken at that keyframe, bit for bit; between keyframes it does not (the
/// negative control: the view moved).
#[test]
fn a_recorded_camera_path_replays_the_same_views() {
    let x = Xvfb::start();
    let dir = fresh_dir("viewer-path");
    let script = "1 key h\n2 key k\n3 key o\n5 drag 80 20\n8 key k\n9 key o\n12 wheel 2\n14 key k\n15 key o\n20 quit\n";
    let out = view_crater_64(&x, &dir, script, &["--record-path", "path.json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "view: {stderr}");
    assert!(!stderr.contains("vulkan:"), "validation messages: {stderr}");
    let path = tetradisp::scene::camera_path::CameraPath::load(&dir.join("path.json")).unwrap();
    assert_eq!(path.keyframes.len(), 3);
    let depth_at = |t: f64, name: &str| {
        let r = Command::new(bin())
            .current_dir(&dir)
            .args(["render", "--preset", "crater", "--size", "64x64"])
            .args(["--camera-path", "path.json", "--path-time", &t.to_string()])
            .args([
                "-o",
                &format!("{name}.png"),
                "--depth-out",
                &format!("{name}.pfm"),
            ])
            .output()
            .unwrap();
        assert!(
            r.status.success(),
            "render: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        tetradisp::image_io::read_pfm(&dir.join(format!("{name}.pfm")))
            .unwrap()
            .2
    };
    let bits = |v: &[f32]| v.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
    for (i, k) in path.keyframes.iter().enumerate() {
        let shot = tetradisp::image_io::read_pfm(&dir.join(format!("view-{i}.pfm")))
            .unwrap()
            .2;
        assert_eq!(
            bits(&depth_at(k.t, &format!("key{i}"))),
            bits(&shot),
            "keyframe {i}"
        );
    }
    let between = (path.keyframes[0].t + path.keyframes[1].t) / 2.0;
    let shot0 = tetradisp::image_io::read_pfm(&dir.join("view-0.pfm"))
        .unwrap()
        .2;
    assert_ne!(
        bits(&depth_at(between, "between")),
        bits(&shot0),
        "the path did not move"
    );
}

/// The HUD is drawn in the presented frame over the image, and nothing else changes: the
/// root window equals the (HUD-less) screenshot outside the HUD's box at (8, 8), and inside it
/// shows the HUD's background, its text and its frame-time graph. The box's size follows its
/// text, so the check is: every differing pixel lies at x ≥ 8 and y ≥ 8.
#[test]
fn the_hud_is_drawn_over_the_frame() {
    let x = Xvfb::start();
    let dir = fresh_dir("viewer-hud");
    let script = dir.join("script.txt");
    // 100 frames before the screenshot: the graph has that many frame times.
    std::fs::write(&script, "100 key o\n400 quit\n").unwrap();
    let (w, h) = (320, 240);
    let shot = dir.join("shot.png");
    let (root, _, _) = view_until_screenshot(
        &x,
        &dir,
        &["--preset", "crater", "--size", &format!("{w}x{h}")],
        &script,
        &shot,
        (w, h),
    );
    let frame = rgb(&shot);
    let (mut outside, mut ink, mut background, mut graph) = (0, 0, 0, 0);
    for (i, (p, q)) in root.iter().zip(&frame).enumerate() {
        let (px, py) = (i as u32 % w, i as u32 / w);
        if px < 8 || py < 8 {
            assert_eq!(p, q, "pixel ({px}, {py}) outside the HUD changed");
            outside += 1;
            continue;
        }
        // The HUD's colours (viewer/hud.rs, heatmap.rs's ink), bytes kept by the sRGB copy.
        match *p {
            [235, 235, 235] => ink += 1,
            [20, 20, 20] => background += 1,
            [90, 200, 120] => graph += 1,
            _ => {}
        }
    }
    assert!(outside >= 8 * (w + h) - 64, "{outside} pixels outside");
    // Text of ≥ 10 lines at ≥ 10 ink pixels a glyph; a graph of ≥ 60 bars of ≥ 1 px × 2 px.
    assert!(ink > 1000, "{ink} text pixels");
    assert!(background > 5000, "{background} background pixels");
    assert!(graph >= 120, "{graph} graph pixels");
    // Negative control: the screenshot itself has none of the HUD's background.
    assert!(frame.iter().filter(|p| **p == [20, 20, 20]).count() < background / 10);
}

/// The heat map key shows, in the window, the counts `render --heatmap` writes for the same
/// view: the root window equals the data rows of the screenshot's heat-map PNG, and that PNG
/// equals `render --scene <printed view> --heatmap fragments`, bit for bit (the same counters
/// of the same frame, coloured by the same function; the copy into the sRGB target and the 1:1
/// blit keep the bytes). Negative control: the window does not show the shaded image.
#[test]
fn the_heat_map_key_shows_what_render_counts() {
    let x = Xvfb::start();
    let dir = fresh_dir("viewer-heat");
    let script = dir.join("script.txt");
    std::fs::write(&script, "2 key h\n3 key f\n4 key o\n300 quit\n").unwrap();
    let shot = dir.join("shot.png");
    let (root, stdout, stderr) = view_until_screenshot(
        &x,
        &dir,
        &["--preset", "crater", "--size", &format!("{W}x{H}")],
        &script,
        &shot,
        (W, H),
    );
    assert!(
        stderr.contains("heat map fragments per pixel: built in"),
        "{stderr}"
    );
    let heat = rgb(&dir.join("shot-fragments.png"));
    let data = &heat[..(W * H) as usize];
    let differing = root.iter().zip(data).filter(|(p, q)| p != q).count();
    assert_eq!(differing, 0, "{differing} pixels differ from the heat map");
    std::fs::write(dir.join("printed.toml"), printed_view(&stdout)).unwrap();
    let r = Command::new(bin())
        .current_dir(&dir)
        .args(["--validate", "render", "--scene", "printed.toml"])
        .args(["--heatmap", "fragments", "-o", "render.png"])
        .output()
        .unwrap();
    assert!(
        r.status.success(),
        "render: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert_eq!(heat, rgb(&dir.join("render-fragments.png")));
    // Both are black where nothing was drawn: compare where the surface is.
    let shaded = rgb(&shot);
    let covered: Vec<usize> = (0..data.len()).filter(|&i| data[i] != [0, 0, 0]).collect();
    assert!(covered.len() > 5000, "{} covered pixels", covered.len());
    let same = covered.iter().filter(|&&i| root[i] == shaded[i]).count();
    assert!(
        same < covered.len() / 100,
        "the window shows the shaded image ({same} of {} covered px equal)",
        covered.len()
    );
}

/// A scene edit the current method cannot draw switches to the scene's default method and
/// says so: crater opens with the slab, and `g` (the smooth mapping, whose prisms share no
/// one map) lands a traversal, where before the build failed and kept the old scene on
/// screen ("the build failed, keeping the last renderer", which the test refuses).
#[test]
fn a_scene_edit_the_method_cannot_draw_switches_to_the_default_method() {
    let x = Xvfb::start();
    let dir = fresh_dir("viewer-method-gives-way");
    let out = view_crater_64(&x, &dir, "3 key g\n60 key p\n80 quit\n", &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "view failed: {stderr}");
    assert!(!stderr.contains("vulkan:"), "validation messages: {stderr}");
    assert!(!stderr.contains("build failed"), "{stderr}");
    let landed = stderr
        .lines()
        .find(|l| l.contains("cannot draw it"))
        .unwrap_or_else(|| panic!("no method change on stderr: {stderr}"));
    assert!(
        landed.contains("mapping Smooth")
            && landed.contains("slab")
            && landed.contains(": traverse")
            && landed.contains("built in"),
        "{landed}"
    );
    assert!(
        stdout.contains("--mode traverse"),
        "the printed view names the traversal: {stdout}"
    );
}

/// `d` rebuilds the renderer with the next `--shading`: crater's slab shades in the ray cast
/// under `auto` (its screenshot's frame report has no resolve pass), one press makes it
/// deferred (the report has one, and the depth is the same bit for bit), and two more bring
/// it back. Control: the run without the key, whose report has none.
#[test]
fn the_shading_key_moves_the_shading_between_the_cast_and_the_resolve() {
    let x = Xvfb::start();
    let dir = fresh_dir("viewer-shading");
    let run = |name: &str, script: &str| {
        let out = view_crater_64(&x, &dir, script, &["--screenshot", &format!("{name}.png")]);
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{name}: {stderr}");
        assert!(
            !stderr.contains("vulkan:"),
            "{name}: validation messages: {stderr}"
        );
        let report: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap(),
        )
        .unwrap();
        let resolves = report["gpu"]
            .as_array()
            .unwrap()
            .iter()
            .any(|s| s["name"].as_str().unwrap().ends_with("resolve"));
        let (_, _, depth) =
            tetradisp::image_io::read_pfm(&dir.join(format!("{name}.pfm"))).unwrap();
        (resolves, depth, stderr)
    };
    let (plain, plain_depth, _) = run("auto", "3 key o\n20 quit\n");
    let (deferred, deferred_depth, stderr) = run("deferred", "3 key d\n40 key o\n60 quit\n");
    let (back, _, _) = run("back", "3 key d\n4 key d\n5 key d\n40 key o\n60 quit\n");
    assert!(!plain, "crater's slab resolved under auto");
    assert!(
        deferred,
        "one d press did not move the shading to the resolve"
    );
    assert!(stderr.contains("shading deferred: built in"), "{stderr}");
    assert!(!back, "three presses did not bring auto back");
    assert_eq!(
        plain_depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
        deferred_depth
            .iter()
            .map(|d| d.to_bits())
            .collect::<Vec<_>>(),
        "the shading changed the depth"
    );
}
