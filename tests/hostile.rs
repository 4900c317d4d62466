//! Hostile inputs and interrupted runs from the command line (issue 26): meshes the
//! traversal cannot walk, SIGINT and SIGTERM at the commit, a closed stdout, a trace that
//! cannot be written, height maps larger than the memory.

mod common;

use std::process::Command;

use common::{refused, runs};

fn tetradisp() -> Command {
    Command::new(common::bin())
}

/// An OBJ grid of n × n quads over [-0.5, 0.5]² (y up), with `edit` applied to its faces.
fn grid_obj(n: usize, edit: impl FnOnce(&mut Vec<[usize; 3]>, &mut Vec<[f32; 5]>)) -> String {
    let mut v: Vec<[f32; 5]> = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (u, w) = (i as f32 / n as f32, j as f32 / n as f32);
            v.push([u - 0.5, 0.0, w - 0.5, u, w]);
        }
    }
    let idx = |i: usize, j: usize| j * (n + 1) + i + 1;
    let mut f = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            f.push([a, d, c]);
            f.push([a, c, b]);
        }
    }
    edit(&mut f, &mut v);
    let mut s = String::new();
    for p in &v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for p in &v {
        s += &format!("vt {} {}\n", p[3], p[4]);
    }
    for t in &f {
        s += &format!("f {0}/{0} {1}/{1} {2}/{2}\n", t[0], t[1], t[2]);
    }
    s
}

/// The traversal walks only meshes it can walk (issue 26): on a duplicated triangle, a
/// flipped one and a non-manifold edge it exits 2 naming the triangles or the edge, while the
/// projected tetrahedra draw all three; on the intact grid (the control) both draw, with the
/// same coverage.
#[test]
fn the_traversal_refuses_meshes_it_cannot_walk() {
    let dir = std::env::temp_dir().join(format!("tetradisp-walk-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let meshes: [(&str, String, Option<&str>); 4] = [
        ("good", grid_obj(8, |_, _| {}), None),
        (
            "dup",
            grid_obj(8, |f, _| f.push(f[40])),
            Some("are the same triangle"),
        ),
        (
            "flip",
            grid_obj(8, |f, _| f[40].swap(1, 2)),
            Some("one is flipped against the other"),
        ),
        (
            "fin",
            grid_obj(8, |f, v| {
                v.push([0.0, 0.3, 0.0, 0.5, 0.7]);
                let [a, b, _] = f[40];
                f.push([a, b, v.len()]);
            }),
            Some("not a manifold"),
        ),
    ];
    for (name, obj, refused_with) in &meshes {
        std::fs::write(dir.join(format!("{name}.obj")), obj).unwrap();
        std::fs::write(
            dir.join(format!("{name}.toml")),
            format!(
                "[mesh]\nkind = \"obj\"\npath = \"{name}.obj\"\n[displacement]\nprocedural = \"sine\"\nresolution = 64\nscale = 0.1\n[camera]\neye = [0.6, 1.2, 0.9]\ntarget = [0.0, 0.0, 0.0]\n[render]\nwidth = 64\nheight = 64\n"
            ),
        )
        .unwrap();
        let render = |mode: &str| {
            let mut c = tetradisp();
            c.current_dir(&dir)
                .args(["--validate", "render", "--scene", &format!("{name}.toml")])
                .args(["--mode", mode, "-o", &format!("{name}-{mode}.png")])
                .args(["--depth-out", &format!("{name}-{mode}.pfm")]);
            c
        };
        runs(&mut render("tetra"));
        match refused_with {
            Some(why) => {
                let stderr = refused(&mut render("traverse"));
                assert!(
                    stderr.contains(why) && stderr.contains("--mode tetra"),
                    "{name}: {stderr}"
                );
            }
            None => {
                runs(&mut render("traverse"));
                let hit = |mode: &str| {
                    let (_, _, d) =
                        tetradisp::image_io::read_pfm(&dir.join(format!("{name}-{mode}.pfm")))
                            .unwrap();
                    d.iter().map(|z| z.is_finite()).collect::<Vec<_>>()
                };
                let (t, w) = (hit("tetra"), hit("traverse"));
                assert!(
                    t.iter().filter(|h| **h).count() > 1000,
                    "the view sees the grid"
                );
                assert_eq!(t, w, "coverage differs on the intact grid");
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The files in `dir`, sorted.
fn listing(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Starts `cmd` paused before its outputs' commit (the test hook), waits until it says so,
/// sends `signal` and returns its exit code and stderr.
fn interrupted_at_commit(cmd: &mut Command, signal: libc::c_int) -> (Option<i32>, String) {
    use std::io::BufRead;
    let mut child = cmd
        .env("TETRADISP_PAUSE_BEFORE_COMMIT", "60000")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let mut seen = String::new();
    for l in lines.by_ref() {
        let l = l.unwrap();
        seen += &l;
        seen.push('\n');
        if l.contains("pausing before the commit") {
            break;
        }
    }
    assert!(
        seen.contains("pausing before the commit"),
        "never paused: {seen}"
    );
    // SAFETY: kill(2) with the pid of our own child, which has not been waited for.
    let killed = unsafe { libc::kill(child.id() as libc::pid_t, signal) };
    assert_eq!(killed, 0, "kill failed");
    for l in lines {
        seen += &l.unwrap();
        seen.push('\n');
    }
    (child.wait().unwrap().code(), seen)
}

/// SIGINT and SIGTERM at the moment every output exists under its temporary name (a test
/// hook pauses there) leave nothing: no final file and no temporary, exit 128 + signal.
/// SIGPIPE does not stop the files: with stdout closed at once, render, compare and perf
/// frames still write what they were asked for. Control: the same render, not interrupted,
/// writes its three files.
#[test]
fn signals_leave_nothing_behind_and_a_closed_pipe_stops_no_output() {
    let dir = std::env::temp_dir().join(format!("tetradisp-signals-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let render = |stem: &str| {
        let mut c = tetradisp();
        c.current_dir(&dir)
            .args([
                "render", "--preset", "crater", "--size", "32x32", "--warmup", "0",
            ])
            .args([
                "-o",
                &format!("{stem}.png"),
                "--depth-out",
                &format!("{stem}.pfm"),
            ])
            .args(["--report", &format!("{stem}.json")]);
        c
    };
    let (code, stderr) = interrupted_at_commit(&mut render("int"), libc::SIGINT);
    assert_eq!(code, Some(130), "{stderr}");
    assert!(
        stderr.contains("removed 3 unfinished output files"),
        "{stderr}"
    );
    assert_eq!(listing(&dir), Vec::<String>::new(), "left behind");
    let (code, stderr) = interrupted_at_commit(&mut render("term"), libc::SIGTERM);
    assert_eq!(code, Some(143), "{stderr}");
    assert_eq!(listing(&dir), Vec::<String>::new(), "left behind");
    // bench writes its folder in one commit too.
    let mut bench = tetradisp();
    bench
        .current_dir(&dir)
        .args([
            "bench",
            "--presets",
            "crater",
            "--samples",
            "2",
            "--sizes",
            "32x32",
        ])
        .args([
            "--views",
            "1",
            "--rounds",
            "1",
            "--no-errors",
            "--quiet",
            "--out",
            "b",
        ]);
    let (code, stderr) = interrupted_at_commit(&mut bench, libc::SIGINT);
    assert_eq!(code, Some(130), "{stderr}");
    assert_eq!(
        listing(&dir.join("b")),
        Vec::<String>::new(),
        "bench left files"
    );
    std::fs::remove_dir(dir.join("b")).unwrap();
    // A trace into a folder that takes no new files is refused before the render (the
    // folder check makes a file there), naming the flag and the user's path; no file is
    // left. (Were the trace's write to fail later, the command's deferred commit would be
    // dropped with it: `output::defer_commits`.)
    let out = render("traced")
        .args(["--trace", "/proc/tetradisp-trace.json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--trace /proc/tetradisp-trace.json: folder /proc does not take new files"),
        "{stderr}"
    );
    assert_eq!(
        listing(&dir),
        Vec::<String>::new(),
        "a refused trace left files"
    );
    // A closed stdout: the reader end is dropped before the command prints anything.
    let closed = |cmd: &mut Command| {
        let mut child = cmd
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    closed(&mut render("pipe"));
    closed(tetradisp().current_dir(&dir).args([
        "compare",
        "pipe.pfm",
        "pipe.pfm",
        "--heatmap",
        "h.png",
    ]));
    closed(
        tetradisp()
            .current_dir(&dir)
            .args(["perf", "frames", "--presets", "crater", "--size", "32x32"])
            .args(["--rounds", "1", "--frames", "1", "--json", "perf.json"]),
    );
    assert_eq!(
        listing(&dir),
        ["h.png", "perf.json", "pipe.json", "pipe.pfm", "pipe.png"],
        "the outputs under a closed pipe"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A plane scene over a procedural sine map of `n`² texels, at 64².
fn map_scene(dir: &std::path::Path, n: u32) -> std::path::PathBuf {
    let p = dir.join(format!("map{n}.toml"));
    std::fs::write(
        &p,
        format!(
            "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 16\n\
             [displacement]\nprocedural = \"sine\"\nresolution = {n}\nscale = 0.1\n\
             [camera]\neye = [1.6, 1.1, 1.9]\ntarget = [0.0, 0.0, 0.0]\n\
             [render]\nwidth = 64\nheight = 64\n"
        ),
    )
    .unwrap();
    p
}

/// Runs `cmd` to the end and returns its exit code, stderr and peak resident memory (bytes,
/// the child's own: wait4, not the children of the whole test process).
// The child is reaped by wait4 below (for its rusage), which clippy cannot see.
#[allow(clippy::zombie_processes)]
fn run_measured(cmd: &mut Command) -> (Option<i32>, String, u64) {
    let mut child = cmd
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    let mut status = 0;
    // SAFETY: all-zero bytes are a valid rusage (plain integers).
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waits for our own child once; `status` and `usage` are valid for writes.
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32, "wait4 failed");
    let code = libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status));
    (code, stderr, usage.ru_maxrss as u64 * 1024)
}

/// Where a height map's memory goes (`scene::map_memory`), held two ways.
/// - The accounting is an upper bound of what a render holds: a 4096² map stays under the
///   footprint's host and device sums plus what the process holds with a 16² map (lavapipe
///   keeps device memory in host memory, so both count). Before the waste was cut it took
///   3.0 GB, over twice that bound; now about 0.74 GB.
/// - A map beyond the device's memory is refused with exit 2 and the figures before the
///   shell is built: `TETRADISP_DEVICE_MEMORY` plays a 64 MB device for a 2048² map (its
///   textures 101 MB). Control: the same map on the real device renders.
#[test]
fn height_map_memory_is_accounted_and_checked_before_work() {
    use tetradisp::scene::heightmap::Wrap;
    use tetradisp::scene::map_memory::MapFootprint;
    let dir = std::env::temp_dir().join(format!("tetradisp-mapmem-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let render = |n: u32| {
        let mut c = tetradisp();
        c.arg("render")
            .arg("--validate")
            .arg("--scene")
            .arg(map_scene(&dir, n))
            .arg("-o")
            .arg(dir.join(format!("out{n}.png")));
        c
    };
    let (code, err, small) = run_measured(&mut render(16));
    assert_eq!(code, Some(0), "{err}");
    let (code, err, large) = run_measured(&mut render(4096));
    assert_eq!(code, Some(0), "{err}");
    // A procedural map has no decoded file (0 bytes a texel).
    let f = MapFootprint::new(4096, 4096, Wrap::Clamp, 0);
    let bound = small + f.host_bytes() + f.device_bytes();
    eprintln!(
        "4096² map: {:.0} MB resident; bound {:.0} MB (16² map {:.0} MB + host {:.0} + device {:.0})",
        large as f64 / 1e6,
        bound as f64 / 1e6,
        small as f64 / 1e6,
        f.host_bytes() as f64 / 1e6,
        f.device_bytes() as f64 / 1e6
    );
    assert!(
        large <= bound,
        "{large} bytes resident, over the accounted {bound}"
    );

    let err = refused(render(2048).env("TETRADISP_DEVICE_MEMORY", "64000000"));
    for words in [
        "2048×2048 height map",
        "gradients 34 MB",
        "cell min-max pyramid 51 MB",
        "needs 100.8 MB of GPU memory",
        "57.6 MB of 64.0 MB",
    ] {
        assert!(err.contains(words), "missing {words:?}: {err}");
    }
    runs(&mut render(2048));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A colour texture over the image limit names its key and file, read from the header
/// (before, the device's own limit named neither); a frame over the device's memory names
/// the flag and the keys that set its size (a 1 GB device played, so that every device
/// refuses the 16384² frame's 10.7 GB).
#[test]
fn size_limits_name_their_file_or_key() {
    let dir = std::env::temp_dir().join(format!("tetradisp-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    image::RgbImage::new(16385, 2)
        .save(dir.join("wide.png"))
        .unwrap();
    let scene = map_scene(&dir, 16);
    let mut text = std::fs::read_to_string(&scene).unwrap();
    text.push_str("[texture]\nmap = \"wide.png\"\n");
    std::fs::write(&scene, text).unwrap();
    let out = dir.join("o.png");
    let err = refused(
        tetradisp()
            .args(["render", "--scene"])
            .arg(&scene)
            .arg("-o")
            .arg(&out),
    );
    for words in ["[texture] map", "wide.png", "16385×2", "at most 16384"] {
        assert!(err.contains(words), "missing {words:?}: {err}");
    }
    let err = refused(
        tetradisp()
            .args([
                "render",
                "--preset",
                "crater",
                "--size",
                "16384x16384",
                "-o",
            ])
            .arg(&out)
            .env("TETRADISP_DEVICE_MEMORY", "1000000000"),
    );
    for words in ["16384×16384 frame", "--size", "[render] width and height"] {
        assert!(err.contains(words), "missing {words:?}: {err}");
    }
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The host checks, on a host played small (`TETRADISP_HOST_MEMORY`): a 1024² PNG height map
/// (its accounting about 50 MB) on a 20 MB host is refused from its header with the
/// breakdown, and a 4000² exact reference (about 2.3 GB at 144 bytes a pixel) on a 1 GB host
/// before its shell is built. Controls: the same map on the real host renders, and a 64²
/// reference on the played host is made.
#[test]
fn host_memory_is_checked_before_decoding_or_tracing() {
    let dir = std::env::temp_dir().join(format!("tetradisp-hostmem-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = image::ImageBuffer::from_fn(1024, 1024, |x, y| {
        image::Luma([((x * 64 + y * 32) % 65536) as u16])
    });
    map.save(dir.join("h.png")).unwrap();
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        std::fs::read_to_string(map_scene(&dir, 16))
            .unwrap()
            .replace("procedural = \"sine\"\nresolution = 16", "map = \"h.png\""),
    )
    .unwrap();
    let out = dir.join("o.png");
    let mut render = tetradisp();
    render
        .args(["render", "--scene"])
        .arg(&scene)
        .arg("-o")
        .arg(&out);
    let err = refused(render.env("TETRADISP_HOST_MEMORY", "20000000"));
    for words in [
        "h.png",
        "1024×1024 height map",
        "heights 4 MB",
        "20 MB available",
    ] {
        assert!(err.contains(words), "missing {words:?}: {err}");
    }
    runs(render.env_remove("TETRADISP_HOST_MEMORY"));

    let reference = |size: &str| {
        let mut c = tetradisp();
        c.args(["reference", "--preset", "crater", "--size", size, "-o"])
            .arg(dir.join("r.png"))
            .env("TETRADISP_HOST_MEMORY", "1000000000");
        c
    };
    let err = refused(&mut reference("4000x4000"));
    for words in ["4000×4000", "144 bytes a pixel", "--size"] {
        assert!(err.contains(words), "missing {words:?}: {err}");
    }
    runs(&mut reference("64x64"));
    std::fs::remove_dir_all(&dir).unwrap();
}
