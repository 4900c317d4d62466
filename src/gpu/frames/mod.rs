//! Frame contexts (Granite's PerFrame): everything one frame in flight needs — command pool
//! and buffer, fence, query pools, uniforms and their descriptor set, a persistently mapped
//! staging ring, a device-local scratch ring and a read-back ring — owned together and
//! recycled when that frame's fence signals. The CPU records frame k+1 while the GPU still
//! runs frame k; a context is reused only after its fence signalled, and its timing results
//! and read-backs are collected at that point (never stalling on a frame that still runs).
//! Renderers ask the frame for memory (`Frame::stage`, `Frame::scratch`) instead of keeping
//! per-slot arrays of their own.

use std::mem::{align_of, size_of};
use std::sync::Arc;
use std::time::Instant;

use ash::vk;
use bytemuck::Pod;
use gpu_allocator::MemoryLocation;

use crate::gpu::breadcrumbs::Breadcrumbs;
use crate::gpu::descriptors::DescriptorSets;
use crate::gpu::memory::Buffer;
use crate::gpu::owned::Owned;
use crate::gpu::staging::{LinearRing, Region};
use crate::gpu::target::{view_depth_from_reverse_z, OffscreenTarget};
use crate::gpu::timing::{CpuTimer, FrameReport, GpuTimer, ScopeTime};
use crate::gpu::{Device, GpuError};
use crate::layout::{FrameUniforms, FRAME_SET};

/// Frames in flight unless a ring is asked for another number.
pub const DEFAULT_FRAMES_IN_FLIGHT: usize = 2;
/// How long a frame may run before its wait reports a hang (with its breadcrumbs).
pub const DEFAULT_FENCE_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(120);

/// Memory handed out by [`Frame::stage`]: where the GPU finds it, and the CPU's view of it.
pub struct Staged<'a, T> {
    pub region: Region,
    pub data: &'a mut [T],
}

/// A frame's read-back of its target, available when the frame retires.
pub struct Readback {
    pub color: image::RgbaImage,
    /// View-axis distance per pixel, row 0 at the top, +inf where nothing was drawn.
    pub depth: Vec<f32>,
}

/// What a frame gives back once its fence signalled.
pub struct RetiredFrame {
    pub report: FrameReport,
    pub readback: Option<Readback>,
}

struct ReadbackRequest {
    color: std::ptr::NonNull<u8>,
    depth: std::ptr::NonNull<u8>,
    width: u32,
    height: u32,
    near: f32,
    far: f32,
}

/// The frame a context holds: its device-wide serial, frame number, and submit time (None:
/// begun but never submitted, e.g. an error while recording).
struct InFlight {
    serial: u64,
    number: u64,
    submitted_at: Option<Instant>,
    /// CLOCK_MONOTONIC ns taken just before the submit call (the GPU may start before the
    /// call returns).
    submit_ns: u64,
}

/// Usage of the staging ring: every way a renderer may read per-frame data in place.
const UPLOAD_USAGE: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::TRANSFER_SRC.as_raw()
        | vk::BufferUsageFlags::VERTEX_BUFFER.as_raw()
        | vk::BufferUsageFlags::INDEX_BUFFER.as_raw()
        | vk::BufferUsageFlags::STORAGE_BUFFER.as_raw()
        | vk::BufferUsageFlags::UNIFORM_BUFFER.as_raw()
        | vk::BufferUsageFlags::INDIRECT_BUFFER.as_raw(),
);
const SCRATCH_USAGE: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::TRANSFER_DST.as_raw()
        | vk::BufferUsageFlags::VERTEX_BUFFER.as_raw()
        | vk::BufferUsageFlags::INDEX_BUFFER.as_raw()
        | vk::BufferUsageFlags::STORAGE_BUFFER.as_raw()
        | vk::BufferUsageFlags::INDIRECT_BUFFER.as_raw(),
);

pub struct FrameContext {
    device: Arc<Device>,
    cmd: vk::CommandBuffer,
    pool: Owned<vk::CommandPool>,
    fence: Owned<vk::Fence>,
    gpu: GpuTimer,
    cpu: CpuTimer,
    uniforms: Buffer,
    frame_set: vk::DescriptorSet,
    upload: LinearRing,
    scratch: LinearRing,
    readback_ring: LinearRing,
    readback: Option<ReadbackRequest>,
    in_flight: Option<InFlight>,
    cpu_done: Vec<ScopeTime>,
    /// Which context of the ring (the trace's frames-in-flight track).
    index: usize,
    breadcrumbs: Breadcrumbs,
    /// Driver switches the frame's renderer used (`Frame::note_switches`).
    switches: Vec<String>,
    /// How long `retire` waits for the fence before it reports a hang.
    fence_timeout: std::time::Duration,
}

impl FrameContext {
    fn new(device: &Arc<Device>, index: usize, set: vk::DescriptorSet) -> Result<Self, GpuError> {
        let label = format!("frame {index}");
        let uniforms = Buffer::new(
            device,
            size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
            &format!("{label} uniforms"),
        )?;
        let gpu = GpuTimer::new(device, &label)?;
        let pool = device.create_command_pool(
            vk::CommandPoolCreateFlags::TRANSIENT,
            &format!("{label} command pool"),
        )?;
        let cmd = device.allocate_command_buffer(&pool, &format!("{label} command buffer"))?;
        let fence = device.create_fence(&format!("{label} fence"))?;
        let info = [vk::DescriptorBufferInfo {
            buffer: uniforms.raw(),
            offset: 0,
            range: vk::WHOLE_SIZE,
        }];
        let write = [vk::WriteDescriptorSet::default()
            .dst_set(set)
            .dst_binding(0)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
            .buffer_info(&info)];
        // SAFETY: `set` is fresh (unused by the GPU); the buffer is live.
        unsafe { device.raw.update_descriptor_sets(&write, &[]) };
        Ok(Self {
            device: device.clone(),
            cmd,
            pool,
            fence,
            gpu,
            cpu: CpuTimer::default(),
            uniforms,
            frame_set: set,
            upload: LinearRing::new(
                device,
                &format!("{label} staging"),
                UPLOAD_USAGE,
                MemoryLocation::CpuToGpu,
            ),
            scratch: LinearRing::new(
                device,
                &format!("{label} scratch"),
                SCRATCH_USAGE,
                MemoryLocation::GpuOnly,
            ),
            readback_ring: LinearRing::new(
                device,
                &format!("{label} read-back"),
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            ),
            readback: None,
            in_flight: None,
            cpu_done: Vec::new(),
            index,
            breadcrumbs: Breadcrumbs::new(device, &label)?,
            switches: Vec::new(),
            fence_timeout: DEFAULT_FENCE_TIMEOUT,
        })
    }

    /// Waits for this context's frame, if any, collects its results and recycles the
    /// context (rings rewound, queries reset, objects waiting on the frame released).
    fn retire(&mut self) -> Result<Option<RetiredFrame>, GpuError> {
        let Some(f) = self.in_flight.take() else {
            return Ok(None);
        };
        let Some(submitted_at) = f.submitted_at else {
            // Never submitted: nothing ran, nothing to collect.
            self.gpu.abandon();
            self.cpu.abandon();
            self.switches.clear();
            self.readback = None;
            self.device.frame_retired(f.serial);
            self.rewind()?;
            return Ok(None);
        };
        let timeout_ns = self.fence_timeout.as_nanos().min(u64::MAX as u128) as u64;
        // SAFETY: the fence belongs to this device and was submitted with this frame.
        let waited = unsafe {
            self.device
                .raw
                .wait_for_fences(&[self.fence.raw()], true, timeout_ns)
        };
        let lost = match waited {
            Ok(()) => self.device.lost_device_injected(),
            Err(vk::Result::TIMEOUT) => Some(format!(
                "frame {} did not finish within {:.1} s",
                f.number,
                self.fence_timeout.as_secs_f64()
            )),
            Err(vk::Result::ERROR_DEVICE_LOST) => Some("the device was lost".to_string()),
            Err(e) => return Err(e.into()),
        };
        if let Some(what) = lost {
            let (done, not) = self.breadcrumbs.read();
            // The frame stays in flight: nothing of it may be reused or destroyed.
            self.in_flight = Some(f);
            return Err(GpuError::Hung {
                what,
                breadcrumbs: crate::gpu::breadcrumbs::describe(
                    self.in_flight.as_ref().map_or(0, |f| f.number),
                    &done,
                    &not,
                ),
            });
        }
        self.breadcrumbs.reset();
        let fence_ms = submitted_at.elapsed().as_secs_f64() * 1e3;
        let fence_ns = crate::trace::now_ns();
        // SAFETY: the fence is signalled and no longer in use.
        unsafe { self.device.raw.reset_fences(&[self.fence.raw()])? };
        let collected = self.gpu.collect()?;
        let calibration = self.device.calibrate();
        let gpu_ns = crate::gpu::calibration::align_to_cpu_clock(
            &collected.ticks,
            calibration,
            f.submit_ns,
            (self.gpu.period_ns(), self.gpu.valid_mask()),
        );
        if crate::trace::enabled() {
            crate::trace::gpu_frame(
                f.number,
                self.index,
                f.submit_ns,
                fence_ns,
                calibration,
                self.gpu.period_ns(),
            );
            for (s, ns) in collected.times.iter().zip(&gpu_ns) {
                crate::trace::gpu_scope(
                    s.name.rsplit('/').next().unwrap_or(&s.name),
                    ns[0],
                    ns[1],
                    f.number,
                );
            }
        }
        let readback = self.readback.take().map(|r| {
            let n = (r.width * r.height) as usize * 4;
            // SAFETY: the fence signalled, so the copies into these host-visible regions
            // (n bytes each, made visible to the host by the frame's final barrier) are
            // done; the read-back ring is rewound only below.
            let (color, depth) = unsafe {
                (
                    std::slice::from_raw_parts(r.color.as_ptr(), n).to_vec(),
                    std::slice::from_raw_parts(r.depth.as_ptr(), n),
                )
            };
            let depth: Vec<f32> = depth
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .map(|d| view_depth_from_reverse_z(d, r.near, r.far))
                .collect();
            Readback {
                color: image::RgbaImage::from_raw(r.width, r.height, color)
                    .unwrap_or_else(|| image::RgbaImage::new(r.width, r.height)),
                depth,
            }
        });
        self.device.frame_retired(f.serial);
        self.rewind()?;
        Ok(Some(RetiredFrame {
            report: FrameReport {
                frame: f.number,
                cpu: std::mem::take(&mut self.cpu_done),
                gpu: collected.times,
                gpu_begin_ms: collected.begins,
                stats: collected.stats,
                submit_to_fence_ms: fence_ms,
                gpu_timing: self.device.features.timestamps,
                submit_ns: f.submit_ns,
                fence_ns,
                gpu_ns,
                calibration,
                switches: std::mem::take(&mut self.switches),
            },
            readback,
        }))
    }

    fn rewind(&mut self) -> Result<(), GpuError> {
        self.upload.rewind()?;
        self.scratch.rewind()?;
        self.readback_ring.rewind()
    }
}

/// The frame contexts plus the layout of the per-frame descriptor set (set 0) that every
/// renderer's pipeline layout starts with. Dropping the ring waits for its frames.
pub struct FrameRing {
    device: Arc<Device>,
    contexts: Vec<FrameContext>,
    next_frame: u64,
    _sets: DescriptorSets,
    frame_set_layout: Owned<vk::DescriptorSetLayout>,
}

impl FrameRing {
    pub fn new(device: &Arc<Device>, frames_in_flight: usize) -> Result<Self, GpuError> {
        let n = frames_in_flight.max(1);
        let frame_set_layout =
            device.create_descriptor_set_layout(FRAME_SET, "frame set layout")?;
        let layouts: Vec<_> = (0..n).map(|_| (&frame_set_layout, FRAME_SET)).collect();
        let names: Vec<String> = (0..n)
            .map(|i| format!("frame {i} descriptor set"))
            .collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let sets = DescriptorSets::new(device, &layouts, &names, "frame descriptor pool")?;
        let contexts = (0..n)
            .map(|i| FrameContext::new(device, i, sets.set(i)))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            device: device.clone(),
            contexts,
            next_frame: 0,
            _sets: sets,
            frame_set_layout,
        })
    }

    /// How long a frame's fence is waited for before the wait reports a hang (default
    /// [`DEFAULT_FENCE_TIMEOUT`]).
    pub fn set_fence_timeout(&mut self, timeout: std::time::Duration) {
        for c in &mut self.contexts {
            c.fence_timeout = timeout;
        }
    }

    pub fn frames_in_flight(&self) -> usize {
        self.contexts.len()
    }

    /// The number the next frame will get.
    pub fn next_frame(&self) -> u64 {
        self.next_frame
    }

    pub fn frame_set_layout(&self) -> vk::DescriptorSetLayout {
        self.frame_set_layout.raw()
    }

    /// Starts the next frame: waits for its context's previous frame and returns that
    /// frame's results alongside the new frame.
    pub fn begin(&mut self) -> Result<(Frame<'_>, Option<RetiredFrame>), GpuError> {
        let number = self.next_frame;
        let n = self.contexts.len();
        let ctx = &mut self.contexts[number as usize % n];
        let retired = ctx.retire()?;
        // SAFETY: the context's previous frame has completed (retired above).
        unsafe {
            self.device
                .raw
                .reset_command_pool(ctx.pool.raw(), vk::CommandPoolResetFlags::empty())?;
            self.device.raw.begin_command_buffer(
                ctx.cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
        }
        self.next_frame += 1;
        let serial = self.device.frame_begun();
        ctx.in_flight = Some(InFlight {
            serial,
            number,
            submitted_at: None,
            submit_ns: 0,
        });
        ctx.cpu.frame = Some(number);
        ctx.cpu.begin("frame");
        ctx.breadcrumbs.mark(&self.device, ctx.cmd, "frame");
        ctx.gpu.begin(ctx.cmd, "frame");
        Ok((
            Frame {
                device: self.device.clone(),
                ctx,
                number,
            },
            retired,
        ))
    }

    /// Waits for every frame still in flight and returns their results in frame order.
    pub fn finish(&mut self) -> Result<Vec<RetiredFrame>, GpuError> {
        let mut out = Vec::new();
        let mut first_error = None;
        for ctx in &mut self.contexts {
            match ctx.retire() {
                Ok(Some(r)) => out.push(r),
                Ok(None) => {}
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        if let Some(e) = first_error {
            return Err(e);
        }
        out.sort_by_key(|r| r.report.frame);
        Ok(out)
    }

    /// Staging blocks created so far, over all contexts (growth events; tests and reports).
    pub fn staging_blocks_created(&self) -> usize {
        self.contexts.iter().map(|c| c.upload.blocks_created).sum()
    }
}

impl Drop for FrameRing {
    fn drop(&mut self) {
        // Frames still in flight must retire, or what waits on them is never released.
        let _ = self.finish();
    }
}

mod frame;
pub use frame::Frame;
