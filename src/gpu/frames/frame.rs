//! One frame being recorded: its uniforms, staging and scratch, read-back, timing scopes,
//! breadcrumbs and submission (with or without a swapchain image to present).

use super::*;

/// One frame being recorded.
pub struct Frame<'a> {
    pub device: Arc<Device>,
    pub(super) ctx: &'a mut FrameContext,
    /// Frame number within its ring.
    pub number: u64,
}

impl<'a> Frame<'a> {
    pub fn cmd(&self) -> vk::CommandBuffer {
        self.ctx.cmd
    }

    pub fn frame_set(&self) -> vk::DescriptorSet {
        self.ctx.frame_set
    }

    pub fn set_uniforms(&mut self, u: &FrameUniforms) -> Result<(), GpuError> {
        let bytes =
            self.ctx.uniforms.mapped_mut().ok_or_else(|| {
                GpuError::Allocation("frame uniforms are not host visible".into())
            })?;
        bytes.copy_from_slice(bytemuck::bytes_of(u));
        Ok(())
    }

    /// `n` values of `T` in this frame's persistently mapped staging ring, aligned for any
    /// use (vertex, index, storage, uniform, indirect); valid until the frame retires.
    pub fn stage<T: Pod>(&mut self, n: usize) -> Result<Staged<'a, T>, GpuError> {
        let bytes = (n * size_of::<T>()) as u64;
        let (region, ptr) = self.ctx.upload.allocate(bytes, self.alignment::<T>())?;
        let data: &'a mut [T] = match ptr {
            // SAFETY: the region is `bytes` bytes of mapped memory aligned for T, handed out
            // once per rewind (no other slice aliases it); the block lives until this frame's
            // context rewinds, which needs the `&'a mut FrameContext` this frame borrows.
            // Any bit pattern is a valid T (Pod).
            Some(p) => unsafe { std::slice::from_raw_parts_mut(p.as_ptr().cast::<T>(), n) },
            None if n == 0 => Default::default(),
            None => {
                return Err(GpuError::Allocation(
                    "the staging ring is not host visible".into(),
                ))
            }
        };
        Ok(Staged { region, data })
    }

    /// `bytes` of device-local memory for this frame (copies of staged data).
    pub fn scratch(&mut self, bytes: u64) -> Result<Region, GpuError> {
        let align = 16u64.max(self.device.limits.min_storage_buffer_offset_alignment);
        Ok(self.ctx.scratch.allocate(bytes, align)?.0)
    }

    fn alignment<T>(&self) -> u64 {
        let l = &self.device.limits;
        (align_of::<T>() as u64)
            .max(16)
            .max(l.min_storage_buffer_offset_alignment)
            .max(l.min_uniform_buffer_offset_alignment)
            .next_power_of_two()
    }

    /// Records a read-back of `target`'s colour and depth (after its last pass), returned
    /// with this frame's results; depth is converted with the view's near and far planes.
    pub fn read_back(
        &mut self,
        target: &OffscreenTarget,
        near: f32,
        far: f32,
    ) -> Result<(), GpuError> {
        let bytes = target.readback_bytes();
        let (color, cp) = self.ctx.readback_ring.allocate(bytes, 16)?;
        let (depth, dp) = self.ctx.readback_ring.allocate(bytes, 16)?;
        let (Some(cp), Some(dp)) = (cp, dp) else {
            return Err(GpuError::Allocation(
                "the read-back ring is not host visible".into(),
            ));
        };
        self.breadcrumb("readback");
        self.gpu_begin("readback");
        target.record_readback(self.ctx.cmd, color, depth);
        self.gpu_end();
        self.ctx.readback = Some(ReadbackRequest {
            color: cp,
            depth: dp,
            width: target.extent.width,
            height: target.extent.height,
            near,
            far,
        });
        Ok(())
    }

    pub fn cpu(&mut self) -> &mut CpuTimer {
        &mut self.ctx.cpu
    }
    pub fn gpu_begin(&mut self, name: &str) {
        self.ctx.gpu.begin(self.ctx.cmd, name)
    }
    pub fn gpu_end(&mut self) {
        self.ctx.gpu.end(self.ctx.cmd)
    }
    /// Names the driver-debugging switches this frame ran with (for its report).
    pub fn note_switches(&mut self, names: &[&str]) {
        self.ctx.switches = names.iter().map(|n| n.to_string()).collect();
    }

    /// Writes a breadcrumb for the pass about to begin (outside rendering; see
    /// `gpu::breadcrumbs`): a frame that never finishes reports the last one written.
    pub fn breadcrumb(&mut self, name: &str) {
        self.ctx.breadcrumbs.mark(&self.device, self.ctx.cmd, name);
    }

    pub fn pass_begin(&mut self, name: &str) {
        self.ctx.gpu.begin_pass(self.ctx.cmd, name)
    }
    pub fn pass_end(&mut self) {
        self.ctx.gpu.end_pass(self.ctx.cmd)
    }

    /// Ends recording and submits; the results come back from a later `begin` or `finish`.
    pub fn submit(self) -> Result<(), GpuError> {
        self.submit_presenting(None)
    }

    /// Like [`Self::submit`], for a frame that draws into a swapchain image: the submission
    /// waits for `(acquired, stage)` before `stage` and signals `rendered` when it is done
    /// (the present waits for it).
    pub fn submit_presenting(
        self,
        present: Option<(vk::Semaphore, vk::PipelineStageFlags2, vk::Semaphore)>,
    ) -> Result<(), GpuError> {
        let ctx = self.ctx;
        let cmd = ctx.cmd;
        ctx.gpu.end(cmd);
        ctx.breadcrumbs.finish(&self.device, cmd);
        ctx.cpu.begin("submit");
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let (waits, signals) = match present {
            Some((acquired, stage, rendered)) => (
                vec![vk::SemaphoreSubmitInfo::default()
                    .semaphore(acquired)
                    .stage_mask(stage)],
                vec![vk::SemaphoreSubmitInfo::default()
                    .semaphore(rendered)
                    .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)],
            ),
            None => (Vec::new(), Vec::new()),
        };
        let submit = [vk::SubmitInfo2::default()
            .command_buffer_infos(&cmds)
            .wait_semaphore_infos(&waits)
            .signal_semaphore_infos(&signals)];
        // SAFETY: `cmd` is fully recorded; the fence is unsignalled (reset at retire); the
        // queue lock is held across the submit.
        unsafe {
            self.device.raw.end_command_buffer(cmd)?;
            if let Some(f) = ctx.in_flight.as_mut() {
                f.submit_ns = crate::trace::now_ns();
            }
            let _queue = self.device.lock_queue();
            self.device
                .raw
                .queue_submit2(self.device.queue, &submit, ctx.fence.raw())?;
        }
        if let Some(f) = ctx.in_flight.as_mut() {
            f.submitted_at = Some(Instant::now());
        }
        ctx.cpu.end();
        ctx.cpu.end(); // "frame"
        ctx.cpu_done = ctx.cpu.take();
        Ok(())
    }
}
