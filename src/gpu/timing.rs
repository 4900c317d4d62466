//! The timing layer: GPU timestamp scopes, pipeline-statistics queries per pass, CPU wall-time
//! scopes, and the frame report that carries them.
//!
//! lavapipe note (DESIGN §5): a timestamp written at any stage but TOP_OF_PIPE makes llvmpipe
//! flush and run the query in every tile, reporting the latest tile's time; a timestamp in the
//! same batch as a draw reads "when the last tile started". So every scope boundary writes
//! TWO timestamps back to back (both at ALL_COMMANDS): the first closes the batch of the work
//! before it, and a scope's time is measured between the FIRST timestamp of its begin pair and
//! the FIRST of its end pair. On a real GPU the second write of each pair costs nothing.

use std::sync::Arc;
use std::time::Instant;

use ash::vk;
use serde::Serialize;

use crate::gpu::owned::Owned;
use crate::gpu::{Device, GpuError};

/// Most GPU scopes one frame may open (each costs 4 timestamps).
pub const MAX_GPU_SCOPES: u32 = 64;
/// Most passes with pipeline statistics in one frame.
pub const MAX_STAT_PASSES: u32 = 16;

const STAT_FLAGS: vk::QueryPipelineStatisticFlags = vk::QueryPipelineStatisticFlags::from_raw(
    vk::QueryPipelineStatisticFlags::INPUT_ASSEMBLY_VERTICES.as_raw()
        | vk::QueryPipelineStatisticFlags::INPUT_ASSEMBLY_PRIMITIVES.as_raw()
        | vk::QueryPipelineStatisticFlags::VERTEX_SHADER_INVOCATIONS.as_raw()
        | vk::QueryPipelineStatisticFlags::CLIPPING_INVOCATIONS.as_raw()
        | vk::QueryPipelineStatisticFlags::CLIPPING_PRIMITIVES.as_raw()
        | vk::QueryPipelineStatisticFlags::FRAGMENT_SHADER_INVOCATIONS.as_raw(),
);
/// Values per statistics query: the six counters (in flag-bit order) and availability.
const STAT_WORDS: usize = 7;

/// Pipeline statistics of one pass. On lavapipe fragment invocations count 16 per touched
/// 4×4 block per triangle, before the depth test: a relative figure, not covered pixels.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq, Eq)]
pub struct PipelineStats {
    pub input_assembly_vertices: u64,
    pub input_assembly_primitives: u64,
    pub vertex_shader_invocations: u64,
    pub clipping_invocations: u64,
    pub clipping_primitives: u64,
    pub fragment_shader_invocations: u64,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ScopeTime {
    /// Path of nested scope names, e.g. `frame/draw`.
    pub name: String,
    pub depth: u32,
    pub ms: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct PassStats {
    pub pass: String,
    #[serde(flatten)]
    pub stats: PipelineStats,
}

/// Everything one frame cost.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FrameReport {
    pub frame: u64,
    pub cpu: Vec<ScopeTime>,
    pub gpu: Vec<ScopeTime>,
    /// Raw begin timestamps in ms since the frame's first, for the ordering check.
    pub gpu_begin_ms: Vec<f64>,
    pub stats: Vec<PassStats>,
    /// CPU wall time from vkQueueSubmit until the fence was seen signalled. With frames in
    /// flight this includes the time the CPU was busy elsewhere before it waited.
    pub submit_to_fence_ms: f64,
    /// False when the device has no timestamps (gpu is then empty).
    pub gpu_timing: bool,
    /// CLOCK_MONOTONIC ns just before vkQueueSubmit2 and when the fence was seen signalled:
    /// the window every GPU scope of the frame must lie in.
    pub submit_ns: u64,
    pub fence_ns: u64,
    /// Each `gpu` scope's [begin, end] on the CPU clock (ns), by `calibration` where the
    /// device calibrates, else by aligning the frame's first timestamp to `submit_ns`.
    pub gpu_ns: Vec<[u64; 2]>,
    pub calibration: Option<crate::gpu::calibration::Calibration>,
    /// Driver-debugging switches that were on (`gpu::switches`).
    pub switches: Vec<String>,
}

impl FrameReport {
    pub fn gpu_ms(&self, name: &str) -> Option<f64> {
        self.gpu
            .iter()
            .find(|s| s.name == name || s.name.ends_with(&format!("/{name}")))
            .map(|s| s.ms)
    }
    pub fn cpu_ms(&self, name: &str) -> Option<f64> {
        self.cpu
            .iter()
            .find(|s| s.name == name || s.name.ends_with(&format!("/{name}")))
            .map(|s| s.ms)
    }
    pub fn pass_stats(&self, pass: &str) -> Option<&PipelineStats> {
        self.stats
            .iter()
            .find(|s| s.pass == pass || s.pass.ends_with(&format!("/{pass}")))
            .map(|s| &s.stats)
    }
}

fn leaf(name: &str) -> &str {
    name.rsplit('/').next().unwrap_or(name)
}

fn scopes_line(scopes: &[ScopeTime]) -> String {
    scopes
        .iter()
        .map(|s| format!("{} {:.3}", leaf(&s.name), s.ms))
        .collect::<Vec<_>>()
        .join(", ")
}

impl std::fmt::Display for FrameReport {
    /// One line: `frame 3 | cpu ms: … | gpu ms: … | draw: ia … | fence … ms`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "frame {} | cpu ms: {}",
            self.frame,
            scopes_line(&self.cpu)
        )?;
        if self.gpu_timing {
            write!(f, " | gpu ms: {}", scopes_line(&self.gpu))?;
        } else {
            write!(f, " | gpu ms: n/a (no timestamps)")?;
        }
        for s in &self.stats {
            let p = &s.stats;
            write!(
                f,
                " | {}: ia {}v/{}p vs {} clip {}/{} fs {}",
                leaf(&s.pass),
                p.input_assembly_vertices,
                p.input_assembly_primitives,
                p.vertex_shader_invocations,
                p.clipping_invocations,
                p.clipping_primitives,
                p.fragment_shader_invocations
            )?;
        }
        write!(f, " | submit→fence {:.3} ms", self.submit_to_fence_ms)?;
        if !self.switches.is_empty() {
            write!(f, " | switches: {}", self.switches.join(", "))?;
        }
        Ok(())
    }
}

/// Nested CPU wall-time scopes of one frame (also trace events while tracing is on).
#[derive(Default)]
pub struct CpuTimer {
    done: Vec<(usize, ScopeTime)>,
    stack: Vec<(String, Instant, usize, u64)>,
    opened: usize,
    /// The frame these scopes belong to (an argument of their trace events).
    pub frame: Option<u64>,
}

impl CpuTimer {
    pub fn begin(&mut self, name: &str) {
        let path = match self.stack.last() {
            Some((parent, ..)) => format!("{parent}/{name}"),
            None => name.to_string(),
        };
        let trace_ns = if crate::trace::enabled() {
            crate::trace::now_ns()
        } else {
            0
        };
        self.stack
            .push((path, Instant::now(), self.opened, trace_ns));
        self.opened += 1;
    }
    pub fn end(&mut self) {
        let Some((name, start, order, trace_ns)) = self.stack.pop() else {
            debug_assert!(false, "CpuTimer::end without begin");
            return;
        };
        if crate::trace::enabled() && trace_ns > 0 {
            crate::trace::cpu_scope(leaf(&name), trace_ns, crate::trace::now_ns(), self.frame);
        }
        let depth = self.stack.len() as u32;
        self.done.push((
            order,
            ScopeTime {
                name,
                depth,
                ms: start.elapsed().as_secs_f64() * 1e3,
            },
        ));
    }
    /// Runs `f` inside a scope.
    pub fn scope<T>(&mut self, name: &str, f: impl FnOnce() -> T) -> T {
        self.begin(name);
        let t = f();
        self.end();
        t
    }
    /// Forgets a frame that was never submitted.
    pub fn abandon(&mut self) {
        self.done.clear();
        self.stack.clear();
        self.opened = 0;
    }

    /// Finished scopes in the order they were opened.
    pub fn take(&mut self) -> Vec<ScopeTime> {
        assert!(
            self.stack.is_empty(),
            "CPU scopes left open: {:?}",
            self.stack.iter().map(|s| &s.0).collect::<Vec<_>>()
        );
        let mut done = std::mem::take(&mut self.done);
        done.sort_by_key(|(order, _)| *order);
        self.opened = 0;
        done.into_iter().map(|(_, s)| s).collect()
    }
}

/// One frame's GPU results.
#[derive(Default)]
pub struct Collected {
    pub times: Vec<ScopeTime>,
    /// Begin timestamps in ms from the frame's first.
    pub begins: Vec<f64>,
    /// Each scope's raw [begin, end] ticks (valid bits only), for the CPU-clock alignment.
    pub ticks: Vec<[u64; 2]>,
    pub stats: Vec<PassStats>,
}

struct GpuScope {
    name: String,
    depth: u32,
    /// First query of the begin pair; the end pair starts at `query + 2`.
    query: u32,
    closed: bool,
}

/// Timestamp and pipeline-statistics query pools of one frame in flight.
pub struct GpuTimer {
    device: Arc<Device>,
    timestamps: Option<Owned<vk::QueryPool>>,
    stats: Option<Owned<vk::QueryPool>>,
    scopes: Vec<GpuScope>,
    stack: Vec<usize>,
    stat_passes: Vec<String>,
    stats_active: bool,
    period_ns: f64,
    valid_mask: u64,
}

impl GpuTimer {
    pub fn new(device: &Arc<Device>, label: &str) -> Result<Self, GpuError> {
        let timestamps = if device.features.timestamps {
            let info = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::TIMESTAMP)
                .query_count(MAX_GPU_SCOPES * 4);
            let pool = device.create_query_pool(&info, &format!("{label} timestamps"))?;
            // SAFETY: host query reset is enabled at device creation (Vulkan 1.2 core).
            unsafe {
                device
                    .raw
                    .reset_query_pool(pool.raw(), 0, MAX_GPU_SCOPES * 4)
            };
            Some(pool)
        } else {
            None
        };
        let stats = if device.features.pipeline_statistics {
            let info = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::PIPELINE_STATISTICS)
                .query_count(MAX_STAT_PASSES)
                .pipeline_statistics(STAT_FLAGS);
            let pool = device.create_query_pool(&info, &format!("{label} pipeline statistics"))?;
            // SAFETY: as above.
            unsafe { device.raw.reset_query_pool(pool.raw(), 0, MAX_STAT_PASSES) };
            Some(pool)
        } else {
            None
        };
        let bits = device.info.timestamp_valid_bits;
        Ok(Self {
            device: device.clone(),
            timestamps,
            stats,
            scopes: Vec::new(),
            stack: Vec::new(),
            stat_passes: Vec::new(),
            stats_active: false,
            period_ns: device.info.timestamp_period as f64,
            valid_mask: if bits >= 64 {
                u64::MAX
            } else {
                (1u64 << bits) - 1
            },
        })
    }

    pub fn period_ns(&self) -> f64 {
        self.period_ns
    }
    pub fn valid_mask(&self) -> u64 {
        self.valid_mask
    }

    fn write_pair(&self, cmd: vk::CommandBuffer, first: u32) {
        let Some(pool) = &self.timestamps else {
            return;
        };
        for q in [first, first + 1] {
            // SAFETY: `cmd` is recording; the query was reset after its last use.
            unsafe {
                self.device.raw.cmd_write_timestamp2(
                    cmd,
                    vk::PipelineStageFlags2::ALL_COMMANDS,
                    pool.raw(),
                    q,
                )
            };
        }
    }

    /// Opens a timed scope (and a debug label of the same name).
    pub fn begin(&mut self, cmd: vk::CommandBuffer, name: &str) {
        let query = self.scopes.len() as u32 * 4;
        assert!(
            query < MAX_GPU_SCOPES * 4,
            "more than {MAX_GPU_SCOPES} GPU scopes in one frame"
        );
        let path = match self.stack.last() {
            Some(&p) => format!("{}/{name}", self.scopes[p].name),
            None => name.to_string(),
        };
        self.device.begin_label(cmd, name);
        self.write_pair(cmd, query);
        self.stack.push(self.scopes.len());
        self.scopes.push(GpuScope {
            name: path,
            depth: self.stack.len() as u32 - 1,
            query,
            closed: false,
        });
    }

    pub fn end(&mut self, cmd: vk::CommandBuffer) {
        let Some(i) = self.stack.pop() else {
            debug_assert!(false, "GpuTimer::end without begin");
            return;
        };
        self.write_pair(cmd, self.scopes[i].query + 2);
        self.scopes[i].closed = true;
        self.device.end_label(cmd);
    }

    /// Opens a scope that also counts pipeline statistics. Statistics queries cannot nest
    /// (one active query per type), so a pass inside another pass is timed without them.
    pub fn begin_pass(&mut self, cmd: vk::CommandBuffer, name: &str) {
        self.begin(cmd, name);
        let Some(pool) = &self.stats else { return };
        if !self.stats_active && (self.stat_passes.len() as u32) < MAX_STAT_PASSES {
            let q = self.stat_passes.len() as u32;
            // SAFETY: `cmd` is recording; the query was reset; no statistics query is active.
            unsafe {
                self.device
                    .raw
                    .cmd_begin_query(cmd, pool.raw(), q, vk::QueryControlFlags::empty())
            };
            let name = self
                .scopes
                .last()
                .map(|s| s.name.clone())
                .unwrap_or_default();
            self.stat_passes.push(name);
            self.stats_active = true;
        }
    }

    pub fn end_pass(&mut self, cmd: vk::CommandBuffer) {
        let Some(&i) = self.stack.last() else {
            debug_assert!(false, "GpuTimer::end_pass without begin_pass");
            return;
        };
        if let Some(pool) = &self.stats {
            if self.stats_active && self.stat_passes.last() == Some(&self.scopes[i].name) {
                let q = self.stat_passes.len() as u32 - 1;
                // SAFETY: ends the query begun in `begin_pass` on the same command buffer.
                unsafe { self.device.raw.cmd_end_query(cmd, pool.raw(), q) };
                self.stats_active = false;
            }
        }
        self.end(cmd);
    }

    /// Forgets a frame that was never submitted (its queries were never written).
    pub fn abandon(&mut self) {
        self.scopes.clear();
        self.stack.clear();
        self.stat_passes.clear();
        self.stats_active = false;
    }

    /// Reads this frame's results (call after its fence signalled), then resets the pools
    /// from the host for the next use of this frame slot.
    pub fn collect(&mut self) -> Result<Collected, GpuError> {
        assert!(self.stack.is_empty(), "GPU scopes left open");
        let mut times = Vec::new();
        let mut begins = Vec::new();
        let mut ticks_out = Vec::new();
        let used = self.scopes.len() as u32 * 4;
        if let (Some(pool), true) = (&self.timestamps, used > 0) {
            let mut raw = vec![[0u64; 2]; used as usize];
            // SAFETY: queries 0..used were written this frame; WITH_AVAILABILITY makes the
            // call non-blocking, and the fence has signalled so all should be available.
            unsafe {
                let _ = self.device.raw.get_query_pool_results(
                    pool.raw(),
                    0,
                    &mut raw,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WITH_AVAILABILITY,
                );
                self.device.raw.reset_query_pool(pool.raw(), 0, used);
            }
            let origin = raw[0][0];
            for s in &self.scopes {
                let (b, e) = (raw[s.query as usize], raw[s.query as usize + 2]);
                if !s.closed || b[1] == 0 || e[1] == 0 {
                    continue; // never written or not available: leave it out, never report 0
                }
                let ticks = e[0].wrapping_sub(b[0]) & self.valid_mask;
                times.push(ScopeTime {
                    name: s.name.clone(),
                    depth: s.depth,
                    ms: ticks as f64 * self.period_ns * 1e-6,
                });
                begins.push(
                    (b[0].wrapping_sub(origin) & self.valid_mask) as f64 * self.period_ns * 1e-6,
                );
                ticks_out.push([b[0] & self.valid_mask, e[0] & self.valid_mask]);
            }
        }
        let mut stats = Vec::new();
        if let (Some(pool), false) = (&self.stats, self.stat_passes.is_empty()) {
            let n = self.stat_passes.len();
            let mut raw = vec![[0u64; STAT_WORDS]; n];
            // SAFETY: as for timestamps; each element holds the six counters and availability.
            unsafe {
                let _ = self.device.raw.get_query_pool_results(
                    pool.raw(),
                    0,
                    &mut raw,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WITH_AVAILABILITY,
                );
                self.device.raw.reset_query_pool(pool.raw(), 0, n as u32);
            }
            for (pass, r) in self.stat_passes.iter().zip(&raw) {
                if r[6] == 0 {
                    continue;
                }
                stats.push(PassStats {
                    pass: pass.clone(),
                    stats: PipelineStats {
                        input_assembly_vertices: r[0],
                        input_assembly_primitives: r[1],
                        vertex_shader_invocations: r[2],
                        clipping_invocations: r[3],
                        clipping_primitives: r[4],
                        fragment_shader_invocations: r[5],
                    },
                });
            }
        }
        self.scopes.clear();
        self.stat_passes.clear();
        Ok(Collected {
            times,
            begins,
            ticks: ticks_out,
            stats,
        })
    }
}
