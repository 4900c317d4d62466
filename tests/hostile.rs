//! Hostile inputs and interrupted runs from the command line (issue 26): meshes the
//! traversal cannot walk, SIGINT and SIGTERM at the commit, a closed stdout, a trace that
//! cannot be written.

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
