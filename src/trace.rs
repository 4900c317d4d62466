//! Trace export (`--trace trace.json`): CPU scopes per thread (rayon workers included) and GPU
//! scopes on one timeline, as Chrome trace-event JSON that Perfetto and chrome://tracing open.
//!
//! Every time is CLOCK_MONOTONIC in nanoseconds, the clock VK_EXT_calibrated_timestamps
//! calibrates the GPU's ticks against (`gpu::calibration`), so GPU scopes land on the same
//! axis as the CPU's. Recording is off unless [`enable`] was called: a disabled [`span`] costs
//! one relaxed atomic load.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::Mutex;

use serde::Serialize;

static ENABLED: AtomicBool = AtomicBool::new(false);
static EVENTS: Mutex<Vec<Event>> = Mutex::new(Vec::new());
static THREADS: Mutex<Vec<(u32, String)>> = Mutex::new(Vec::new());
static NEXT_TID: AtomicU32 = AtomicU32::new(1);

/// Process ids of the two timelines in the file.
pub const CPU_PID: u32 = 1;
pub const GPU_PID: u32 = 2;

thread_local! {
    static TID: Cell<u32> = const { Cell::new(0) };
}

/// CLOCK_MONOTONIC now, in ns (the CPU clock of `VK_TIME_DOMAIN_CLOCK_MONOTONIC_EXT`).
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec; CLOCK_MONOTONIC exists on every Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// One complete ("X") event.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    pub name: String,
    pub pid: u32,
    pub tid: u32,
    pub begin_ns: u64,
    pub end_ns: u64,
    /// The frame it belongs to (GPU scopes, frame-level CPU scopes), if any.
    pub frame: Option<u64>,
}

pub fn enable() {
    ENABLED.store(true, Ordering::Relaxed);
}

pub fn enabled() -> bool {
    ENABLED.load(Ordering::Relaxed)
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// This thread's track id; the first call names the track (rayon workers by their index).
fn thread_id() -> u32 {
    TID.with(|t| {
        if t.get() == 0 {
            let id = NEXT_TID.fetch_add(1, Ordering::Relaxed);
            t.set(id);
            let name = match (rayon::current_thread_index(), std::thread::current().name()) {
                (Some(i), _) => format!("rayon worker {i}"),
                (None, Some(n)) => n.to_string(),
                (None, None) => format!("thread {id}"),
            };
            lock(&THREADS).push((id, name));
        }
        t.get()
    })
}

/// Records a CPU scope of the calling thread.
pub fn cpu_scope(name: &str, begin_ns: u64, end_ns: u64, frame: Option<u64>) {
    if !enabled() {
        return;
    }
    let tid = thread_id();
    lock(&EVENTS).push(Event {
        name: name.to_string(),
        pid: CPU_PID,
        tid,
        begin_ns,
        end_ns,
        frame,
    });
}

/// Records a GPU scope, already converted to CLOCK_MONOTONIC ns. Track 0 is the queue.
pub fn gpu_scope(name: &str, begin_ns: u64, end_ns: u64, frame: u64) {
    if !enabled() {
        return;
    }
    lock(&EVENTS).push(Event {
        name: name.to_string(),
        pid: GPU_PID,
        tid: 0,
        begin_ns,
        end_ns,
        frame: Some(frame),
    });
}

/// First track of the frames-in-flight windows (submit → fence seen) on the GPU timeline:
/// one track per frame context, since the windows of frames in flight overlap.
pub const FRAMES_TID: u32 = 1;

/// Records frame `frame`'s submit→fence window (on its context's track) and folds its calibration (if any) into the
/// run's clock-alignment summary.
pub fn gpu_frame(
    frame: u64,
    context: usize,
    submit_ns: u64,
    fence_ns: u64,
    calibration: Option<crate::gpu::calibration::Calibration>,
    period_ns: f64,
) {
    if !enabled() {
        return;
    }
    lock(&EVENTS).push(Event {
        name: format!("frame {frame} submit→fence"),
        pid: GPU_PID,
        tid: FRAMES_TID + context as u32,
        begin_ns: submit_ns,
        end_ns: fence_ns,
        frame: Some(frame),
    });
    let mut a = lock(&ALIGNMENT);
    match calibration {
        Some(c) => {
            let offset = c.offset_ns(period_ns);
            if a.calibrations == 0 {
                a.first = Some((offset, c.cpu_ns));
            }
            a.summary.method = "calibrated (VK_EXT_calibrated_timestamps, once per frame)".into();
            a.summary.calibrations += 1;
            a.summary.max_deviation_ns = a.summary.max_deviation_ns.max(c.max_deviation_ns);
            if let Some((o0, t0)) = a.first {
                a.summary.drift_ns = (offset - o0) as i64;
                a.summary.span_s = c.cpu_ns.saturating_sub(t0) as f64 * 1e-9;
            }
            a.calibrations += 1;
        }
        None if a.calibrations == 0 => {
            a.summary.method = "approximate: no VK_EXT_calibrated_timestamps; each frame's first GPU timestamp placed at its submit time".into();
        }
        None => {}
    }
}

#[derive(Default)]
struct Alignment {
    summary: ClockAlignment,
    first: Option<(i128, u64)>,
    calibrations: u64,
}

static ALIGNMENT: Mutex<Alignment> = Mutex::new(Alignment {
    summary: ClockAlignment {
        method: String::new(),
        calibrations: 0,
        max_deviation_ns: 0,
        drift_ns: 0,
        span_s: 0.0,
    },
    first: None,
    calibrations: 0,
});

/// The run's clock-alignment summary so far.
pub fn alignment() -> ClockAlignment {
    lock(&ALIGNMENT).summary.clone()
}

/// A scope that records itself when dropped (on the thread that made it).
pub struct Span {
    name: &'static str,
    begin_ns: u64,
}

/// Opens a CPU span named `name` on this thread; `None` costs nothing when tracing is off.
pub fn span(name: &'static str) -> Option<Span> {
    enabled().then(|| Span {
        name,
        begin_ns: now_ns(),
    })
}

impl Drop for Span {
    fn drop(&mut self) {
        cpu_scope(self.name, self.begin_ns, now_ns(), None);
    }
}

/// What the trace says about the GPU clock's alignment (written into the file's metadata).
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct ClockAlignment {
    /// "calibrated" (VK_EXT_calibrated_timestamps, per frame) or the stated approximation.
    pub method: String,
    pub calibrations: u64,
    /// Largest maxDeviation the driver reported for a calibration, ns.
    pub max_deviation_ns: u64,
    /// Change of the GPU→CPU clock offset from the first calibration to the last, ns, and
    /// the run's span between them, s (drift = the one over the other).
    pub drift_ns: i64,
    pub span_s: f64,
}

/// Takes every event recorded so far (and the thread names).
pub fn take() -> (Vec<Event>, Vec<(u32, String)>) {
    let events = std::mem::take(&mut *lock(&EVENTS));
    let threads = lock(&THREADS).clone();
    (events, threads)
}

#[derive(Serialize)]
struct JsonEvent<'a> {
    name: &'a str,
    cat: &'static str,
    ph: &'static str,
    /// Microseconds, as the format wants; fractional, so ns survive.
    ts: f64,
    dur: f64,
    pid: u32,
    tid: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    args: Option<serde_json::Value>,
}

/// The Chrome trace-event JSON of `events`; times relative to the earliest event.
pub fn to_json(
    events: &[Event],
    threads: &[(u32, String)],
    alignment: &ClockAlignment,
) -> serde_json::Value {
    let origin = events.iter().map(|e| e.begin_ns).min().unwrap_or(0);
    let us = |ns: u64| ns.saturating_sub(origin) as f64 / 1e3;
    let mut out: Vec<serde_json::Value> = Vec::with_capacity(events.len() + threads.len() + 2);
    let meta = |pid: u32, tid: u32, what: &str, name: &str| {
        serde_json::json!({"name": what, "ph": "M", "pid": pid, "tid": tid,
            "args": {"name": name}})
    };
    out.push(meta(CPU_PID, 0, "process_name", "CPU"));
    out.push(meta(GPU_PID, 0, "process_name", "GPU"));
    out.push(meta(GPU_PID, 0, "thread_name", "graphics queue"));
    let mut contexts: Vec<u32> = events
        .iter()
        .filter(|e| e.pid == GPU_PID && e.tid >= FRAMES_TID)
        .map(|e| e.tid)
        .collect();
    contexts.sort_unstable();
    contexts.dedup();
    for tid in contexts {
        let name = format!("frame context {} (submit→fence)", tid - FRAMES_TID);
        out.push(meta(GPU_PID, tid, "thread_name", &name));
    }
    for (tid, name) in threads {
        out.push(meta(CPU_PID, *tid, "thread_name", name));
    }
    // Longer scopes first at equal begins, so viewers nest children under their parents.
    let mut sorted: Vec<&Event> = events.iter().collect();
    sorted.sort_by_key(|e| (e.begin_ns, std::cmp::Reverse(e.end_ns)));
    for e in sorted {
        let ev = JsonEvent {
            name: &e.name,
            cat: if e.pid == GPU_PID { "gpu" } else { "cpu" },
            ph: "X",
            ts: us(e.begin_ns),
            dur: e.end_ns.saturating_sub(e.begin_ns) as f64 / 1e3,
            pid: e.pid,
            tid: e.tid,
            args: e.frame.map(|f| serde_json::json!({ "frame": f })),
        };
        out.push(serde_json::to_value(ev).unwrap_or_default());
    }
    serde_json::json!({
        "traceEvents": out,
        "displayTimeUnit": "ms",
        "otherData": {
            "clock": "CLOCK_MONOTONIC",
            "origin_ns": origin,
            "gpu_clock_alignment": alignment,
        },
    })
}

/// `events` as Chrome trace-event JSON text.
pub fn json_text(
    events: &[Event],
    threads: &[(u32, String)],
    alignment: &ClockAlignment,
) -> crate::Result<String> {
    serde_json::to_string(&to_json(events, threads, alignment))
        .map_err(|e| crate::Error::Runtime(format!("trace: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_has_complete_events_in_microseconds_and_named_tracks() {
        let events = vec![
            Event {
                name: "frame".into(),
                pid: CPU_PID,
                tid: 1,
                begin_ns: 1_000_000,
                end_ns: 3_500_000,
                frame: Some(7),
            },
            Event {
                name: "draw".into(),
                pid: GPU_PID,
                tid: 0,
                begin_ns: 2_000_000,
                end_ns: 2_250_500,
                frame: Some(7),
            },
        ];
        let v = to_json(&events, &[(1, "main".into())], &ClockAlignment::default());
        let evs = v["traceEvents"].as_array().unwrap();
        let x: Vec<_> = evs.iter().filter(|e| e["ph"] == "X").collect();
        assert_eq!(x.len(), 2);
        assert_eq!(x[0]["ts"], 0.0);
        assert_eq!(x[0]["dur"], 2500.0);
        assert_eq!(x[1]["ts"], 1000.0);
        assert_eq!(x[1]["dur"], 250.5);
        assert_eq!(x[1]["cat"], "gpu");
        assert_eq!(x[1]["args"]["frame"], 7);
        assert!(evs
            .iter()
            .any(|e| e["ph"] == "M" && e["tid"] == 1 && e["args"]["name"] == "main"));
    }

    #[test]
    fn spans_record_only_when_enabled_and_rayon_workers_get_their_own_tracks() {
        // Tracing is process-wide: this is the only unit test that enables it.
        assert!(span("before").is_none() || enabled());
        enable();
        {
            let _s = span("outer");
        }
        use rayon::prelude::*;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            (0..64).into_par_iter().for_each(|_| {
                let _s = span("work");
                std::thread::sleep(std::time::Duration::from_micros(50));
            })
        });
        let (events, threads) = take();
        let outer: Vec<_> = events.iter().filter(|e| e.name == "outer").collect();
        assert_eq!(outer.len(), 1);
        assert!(outer[0].end_ns >= outer[0].begin_ns);
        let work: Vec<_> = events.iter().filter(|e| e.name == "work").collect();
        assert_eq!(work.len(), 64);
        for w in &work {
            let name = &threads.iter().find(|(t, _)| *t == w.tid).unwrap().1;
            assert!(name.starts_with("rayon worker"), "{name}");
            assert_ne!(w.tid, outer[0].tid);
        }
    }
}
