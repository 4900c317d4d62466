//! Every output flag of every command, from clap's own definitions, is checked before any
//! work: pointed into a folder that cannot exist (under /proc, which refuses new entries) or
//! into /proc itself (a folder that takes no new files),
//! the command exits 2 within seconds, naming the flag, although its arguments ask for work
//! that takes far longer (big renders, many frames, the default sweep). Every path-valued flag
//! clap defines must be classified below as an input or an output, so a new output flag
//! without this check fails the test.

use std::process::Command;
use std::time::{Duration, Instant};

use clap::CommandFactory;

/// Path-valued flags that are read, not written: (command path, long flag or positional id).
const INPUTS: &[(&str, &str)] = &[
    ("render", "scene"),
    ("render", "camera-path"),
    ("bench", "camera-path"),
    ("perf frames", "camera-path"),
    ("reference", "scene"),
    ("compare", "reference"),
    ("compare", "test"),
    ("compare", "images"),
    ("diff", "a"),
    ("diff", "b"),
    ("soak", "scene"),
    ("probe", "scene"),
    ("shaders", "scene"),
    ("view", "scene"),
    ("view", "script"),
    ("view", "play"),
    ("shell", "scene"),
];

/// An output flag and how to run it: the arguments before the flag (work that would take
/// long if it started), the flag, and the file name it gets under the bad folder.
struct Output {
    command: &'static str,
    flag: &'static str,
    args: &'static [&'static str],
    file: &'static str,
}

const BIG_RENDER: &[&str] = &[
    "render",
    "--preset",
    "crater",
    "--size",
    "4000x4000",
    "--frames",
    "200",
];

const OUTPUTS: &[Output] = &[
    Output {
        command: "",
        flag: "trace",
        args: BIG_RENDER,
        file: "t.json",
    },
    Output {
        command: "render",
        flag: "output",
        args: BIG_RENDER,
        file: "o.png",
    },
    Output {
        command: "render",
        flag: "depth-out",
        args: BIG_RENDER,
        file: "o.pfm",
    },
    Output {
        command: "render",
        flag: "report",
        args: BIG_RENDER,
        file: "o.json",
    },
    Output {
        command: "render",
        flag: "csv",
        args: BIG_RENDER,
        file: "o.csv",
    },
    Output {
        command: "render",
        flag: "heatmap-out",
        args: &[
            "render",
            "--preset",
            "crater",
            "--size",
            "4000x4000",
            "--frames",
            "200",
            "--heatmap",
            "fragments",
        ],
        file: "h.png",
    },
    // The default sweep takes minutes.
    Output {
        command: "bench",
        flag: "out",
        args: &["bench"],
        file: "b",
    },
    Output {
        command: "perf frames",
        flag: "json",
        args: &["perf", "frames", "--rounds", "50"],
        file: "p.json",
    },
    Output {
        command: "reference",
        flag: "output",
        args: &["reference", "--preset", "crater", "--size", "8000x8000"],
        file: "r.png",
    },
    Output {
        command: "reference",
        flag: "depth-out",
        args: &["reference", "--preset", "crater", "--size", "8000x8000"],
        file: "r.pfm",
    },
    Output {
        command: "compare",
        flag: "heatmap",
        args: &["compare", "{a.pfm}", "{a.pfm}"],
        file: "h.png",
    },
    Output {
        command: "diff",
        flag: "json",
        args: &["diff", "{d.json}", "{d.json}"],
        file: "d.json",
    },
    Output {
        command: "stress",
        flag: "out",
        args: &["stress"],
        file: "s",
    },
    Output {
        command: "probe",
        flag: "json",
        args: &["probe", "--preset", "crater", "--pixel", "5,5"],
        file: "p.json",
    },
    Output {
        command: "shaders",
        flag: "dump-spirv",
        args: &["shaders", "--stats"],
        file: "spv",
    },
    // The window is never opened: the check comes before the display's.
    Output {
        command: "view",
        flag: "screenshot",
        args: &["view", "--preset", "crater"],
        file: "v.png",
    },
    Output {
        command: "view",
        flag: "record-path",
        args: &["view", "--preset", "crater"],
        file: "v.json",
    },
];

/// Every path-valued argument: (command path, long flag or positional id).
fn path_flags() -> Vec<(String, String)> {
    fn walk(c: &clap::Command, path: &str, out: &mut Vec<(String, String)>) {
        for a in c.get_arguments() {
            if a.get_value_parser().type_id() == clap::builder::ValueParser::path_buf().type_id() {
                let name = a.get_long().unwrap_or(a.get_id().as_str()).to_string();
                // Global flags are listed once, at the top.
                if !a.is_global_set() || path.is_empty() {
                    out.push((path.to_string(), name));
                }
            }
        }
        for s in c.get_subcommands() {
            let p = if path.is_empty() {
                s.get_name().to_string()
            } else {
                format!("{path} {}", s.get_name())
            };
            walk(s, &p, out);
        }
    }
    let mut out = Vec::new();
    walk(&tetradisp::cli::Cli::command(), "", &mut out);
    out
}

#[test]
fn every_path_flag_is_an_input_or_a_checked_output() {
    let flags = path_flags();
    assert!(
        flags.len() >= 30,
        "clap lists {} path flags: {flags:?}",
        flags.len()
    );
    for (command, flag) in &flags {
        let input = INPUTS.iter().any(|(c, f)| c == command && f == flag);
        let output = OUTPUTS
            .iter()
            .any(|o| o.command == command && o.flag == flag);
        assert!(
            input ^ output,
            "`{command} --{flag}`: a path flag neither listed as an input nor checked as an output"
        );
    }
    // --capture FRAMES:FILE.rdc is an output whose value is not a bare path.
    let mut all: Vec<(&str, &str, Vec<&str>, &str)> = OUTPUTS
        .iter()
        .map(|o| (o.command, o.flag, o.args.to_vec(), o.file))
        .collect();
    all.push(("", "capture", BIG_RENDER.to_vec(), "c.rdc"));

    let dir = std::env::temp_dir().join(format!("tetradisp-output-flags-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // Valid inputs for the commands that need them (the check must not hide behind an
    // input error).
    tetradisp::image_io::write_pfm(&dir.join("a.pfm"), 2, 1, &[1.0, 2.0]).unwrap();
    std::fs::write(
        dir.join("d.json"),
        r#"{"kind": "perf frames", "environment": {}, "rows": []}"#,
    )
    .unwrap();
    // A folder that does not exist, and one that exists but takes no new files.
    let bad_places = ["/proc/tetradisp-no-such-folder/", "/proc/"];
    for ((command, flag, args, file), place) in all
        .iter()
        .flat_map(|o| bad_places.iter().map(move |p| (o.clone(), *p)))
    {
        let bad = format!("{place}{file}");
        let value = if flag == "capture" {
            format!("1:{bad}")
        } else {
            bad.clone()
        };
        let args: Vec<String> = args
            .iter()
            .map(
                |a| match a.strip_prefix('{').and_then(|a| a.strip_suffix('}')) {
                    Some(name) => dir.join(name).display().to_string(),
                    None => a.to_string(),
                },
            )
            .collect();
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_tetradisp"));
        cmd.current_dir(&dir).env("DISPLAY", ":0");
        let long = format!("--{flag}");
        if command.is_empty() {
            cmd.args([long.as_str(), value.as_str()]).args(&args);
        } else {
            cmd.args(&args).args([long.as_str(), value.as_str()]);
        }
        let t0 = Instant::now();
        let out = cmd.output().unwrap();
        let took = t0.elapsed();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{command} {long}: {stderr}");
        // The flag as the user spelled it, or its short form (-o for --output).
        assert!(
            stderr.contains(&long) || (flag == "output" && stderr.contains("-o ")),
            "{command} {long}: the message names no flag: {stderr}"
        );
        // Loading the scene and building a device is allowed; the work is not (a 4000²
        // render of 200 frames, the default sweep, 50 rounds each take minutes here).
        assert!(
            took < Duration::from_secs(10),
            "{command} {long}: refused only after {took:?}: {stderr}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
