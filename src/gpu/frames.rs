//! Frames in flight: per-frame command buffer, fence, query pools, uniform buffer and
//! descriptor set. The CPU records frame k+1 while the GPU still runs frame k; a slot is
//! reused only after its fence signalled, and its timing results are read at that point
//! (never stalling on a frame that is still running).

use std::sync::Arc;
use std::time::Instant;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::memory::Buffer;
use crate::gpu::shaders::FrameUniforms;
use crate::gpu::timing::{CpuTimer, FrameReport, GpuTimer};
use crate::gpu::{Device, GpuError};

pub const FRAMES_IN_FLIGHT: usize = 2;

pub struct FrameSlot {
    device: Arc<Device>,
    pool: vk::CommandPool,
    pub cmd: vk::CommandBuffer,
    fence: vk::Fence,
    pub gpu: GpuTimer,
    pub cpu: CpuTimer,
    uniforms: Buffer,
    pub frame_set: vk::DescriptorSet,
    /// Frame number and submit time of the work in flight, if any.
    submitted: Option<(u64, Instant)>,
    cpu_done: Vec<crate::gpu::timing::ScopeTime>,
}

impl FrameSlot {
    fn new(device: &Arc<Device>, index: usize, set: vk::DescriptorSet) -> Result<Self, GpuError> {
        // Owned (RAII) parts first, so a failure below leaks nothing they hold.
        let uniforms = Buffer::new(
            device,
            std::mem::size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
            &format!("frame {index} uniforms"),
        )?;
        let gpu = GpuTimer::new(device, &format!("frame {index}"))?;
        let buffer_info = [vk::DescriptorBufferInfo {
            buffer: uniforms.raw,
            offset: 0,
            range: vk::WHOLE_SIZE,
        }];
        let write = [vk::WriteDescriptorSet::default()
            .dst_set(set)
            .dst_binding(0)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
            .buffer_info(&buffer_info)];
        // SAFETY: `set` is unused by the GPU (fresh); the buffer is live.
        unsafe { device.raw.update_descriptor_sets(&write, &[]) };
        device.set_name(set, &format!("frame {index} descriptor set"));
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(device.queue_family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: valid create infos on a live device; the objects are destroyed in Drop.
        let (pool, cmd, fence) = unsafe {
            let pool = device.raw.create_command_pool(&pool_info, None)?;
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            let cmd = device.raw.allocate_command_buffers(&alloc)?[0];
            let fence = device
                .raw
                .create_fence(&vk::FenceCreateInfo::default(), None)?;
            (pool, cmd, fence)
        };
        device.set_name(pool, &format!("frame {index} command pool"));
        device.set_name(cmd, &format!("frame {index} command buffer"));
        device.set_name(fence, &format!("frame {index} fence"));
        Ok(Self {
            device: device.clone(),
            pool,
            cmd,
            fence,
            gpu,
            cpu: CpuTimer::default(),
            uniforms,
            frame_set: set,
            submitted: None,
            cpu_done: Vec::new(),
        })
    }

    /// Waits for this slot's work, if any, and returns its report.
    fn retire(&mut self) -> Result<Option<FrameReport>, GpuError> {
        let Some((frame, submitted_at)) = self.submitted.take() else {
            return Ok(None);
        };
        // SAFETY: the fence belongs to this device and was submitted with this slot's work.
        unsafe {
            self.device
                .raw
                .wait_for_fences(&[self.fence], true, u64::MAX)?;
        }
        let fence_ms = submitted_at.elapsed().as_secs_f64() * 1e3;
        // SAFETY: the fence is signalled and no longer in use.
        unsafe { self.device.raw.reset_fences(&[self.fence])? };
        let (gpu, gpu_begin_ms, stats) = self.gpu.collect()?;
        Ok(Some(FrameReport {
            frame,
            cpu: std::mem::take(&mut self.cpu_done),
            gpu,
            gpu_begin_ms,
            stats,
            submit_to_fence_ms: fence_ms,
            gpu_timing: self.device.features.timestamps,
        }))
    }
}

impl Drop for FrameSlot {
    fn drop(&mut self) {
        // SAFETY: wait for the slot's work, then destroy what it owns (buffers free themselves).
        unsafe {
            if self.submitted.is_some() {
                let _ = self
                    .device
                    .raw
                    .wait_for_fences(&[self.fence], true, u64::MAX);
            }
            self.device.raw.destroy_fence(self.fence, None);
            self.device.raw.destroy_command_pool(self.pool, None);
        }
    }
}

/// The ring of frame slots plus the layout of the per-frame descriptor set (set 0) that
/// every renderer's pipeline layout starts with.
pub struct FrameRing {
    device: Arc<Device>,
    slots: Vec<FrameSlot>,
    next_frame: u64,
    pub frame_set_layout: vk::DescriptorSetLayout,
    descriptor_pool: vk::DescriptorPool,
}

impl FrameRing {
    pub fn new(device: &Arc<Device>) -> Result<Self, GpuError> {
        let binding = [vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::ALL_GRAPHICS)];
        let sizes = [vk::DescriptorPoolSize {
            ty: vk::DescriptorType::UNIFORM_BUFFER,
            descriptor_count: FRAMES_IN_FLIGHT as u32,
        }];
        // SAFETY: valid create infos; destroyed in Drop after the slots.
        let (layout, pool, sets) = unsafe {
            let layout = device.raw.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&binding),
                None,
            )?;
            let pool = device.raw.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(FRAMES_IN_FLIGHT as u32)
                    .pool_sizes(&sizes),
                None,
            )?;
            let layouts = [layout; FRAMES_IN_FLIGHT];
            let sets = device.raw.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(&layouts),
            )?;
            (layout, pool, sets)
        };
        device.set_name(layout, "frame set layout");
        device.set_name(pool, "frame descriptor pool");
        let slots = sets
            .iter()
            .enumerate()
            .map(|(i, &s)| FrameSlot::new(device, i, s))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            device: device.clone(),
            slots,
            next_frame: 0,
            frame_set_layout: layout,
            descriptor_pool: pool,
        })
    }

    /// Starts the next frame: waits for the slot's previous use and returns that frame's
    /// report alongside the new frame's context.
    pub fn begin(&mut self) -> Result<(Frame<'_>, Option<FrameReport>), GpuError> {
        let frame = self.next_frame;
        self.next_frame += 1;
        let device = self.device.clone();
        let slot = &mut self.slots[frame as usize % FRAMES_IN_FLIGHT];
        let report = slot.retire()?;
        // SAFETY: the slot's previous work has completed (retired above).
        unsafe {
            device
                .raw
                .reset_command_pool(slot.pool, vk::CommandPoolResetFlags::empty())?;
            device.raw.begin_command_buffer(
                slot.cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
        }
        slot.cpu.begin("frame");
        slot.gpu.begin(slot.cmd, "frame");
        Ok((
            Frame {
                device,
                slot,
                frame,
            },
            report,
        ))
    }

    /// Waits for every frame still in flight and returns their reports in frame order.
    pub fn finish(&mut self) -> Result<Vec<FrameReport>, GpuError> {
        let mut reports = Vec::new();
        for slot in &mut self.slots {
            if let Some(r) = slot.retire()? {
                reports.push(r);
            }
        }
        reports.sort_by_key(|r| r.frame);
        Ok(reports)
    }
}

impl Drop for FrameRing {
    fn drop(&mut self) {
        self.slots.clear();
        // SAFETY: the slots (and their sets' users) are gone; the sets die with the pool.
        unsafe {
            self.device
                .raw
                .destroy_descriptor_pool(self.descriptor_pool, None);
            self.device
                .raw
                .destroy_descriptor_set_layout(self.frame_set_layout, None);
        }
    }
}

/// One frame being recorded.
pub struct Frame<'a> {
    pub device: Arc<Device>,
    slot: &'a mut FrameSlot,
    pub frame: u64,
}

impl Frame<'_> {
    pub fn cmd(&self) -> vk::CommandBuffer {
        self.slot.cmd
    }
    pub fn frame_set(&self) -> vk::DescriptorSet {
        self.slot.frame_set
    }
    pub fn set_uniforms(&mut self, u: &FrameUniforms) {
        let bytes = self
            .slot
            .uniforms
            .mapped_mut()
            .expect("uniforms are host visible");
        bytes.copy_from_slice(bytemuck::bytes_of(u));
    }
    pub fn cpu(&mut self) -> &mut CpuTimer {
        &mut self.slot.cpu
    }
    pub fn gpu_begin(&mut self, name: &str) {
        self.slot.gpu.begin(self.slot.cmd, name)
    }
    pub fn gpu_end(&mut self) {
        self.slot.gpu.end(self.slot.cmd)
    }
    pub fn pass_begin(&mut self, name: &str) {
        self.slot.gpu.begin_pass(self.slot.cmd, name)
    }
    pub fn pass_end(&mut self) {
        self.slot.gpu.end_pass(self.slot.cmd)
    }
    /// Index of this frame's slot (per-slot resources such as staging areas).
    pub fn slot_index(&self) -> usize {
        self.frame as usize % FRAMES_IN_FLIGHT
    }

    /// Ends recording and submits; the report comes back from a later `begin` or `finish`.
    pub fn submit(self) -> Result<(), GpuError> {
        let cmd = self.slot.cmd;
        self.slot.gpu.end(cmd);
        self.slot.cpu.begin("submit");
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
        // SAFETY: `cmd` is fully recorded; the fence is unsignalled (reset at retire).
        unsafe {
            self.device.raw.end_command_buffer(cmd)?;
            self.device
                .raw
                .queue_submit2(self.device.queue, &submit, self.slot.fence)?;
        }
        self.slot.submitted = Some((self.frame, Instant::now()));
        self.slot.cpu.end();
        self.slot.cpu.end(); // "frame"
        self.slot.cpu_done = self.slot.cpu.take();
        Ok(())
    }
}
