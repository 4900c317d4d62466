//! What capture tools and tests see of the device: object names, command-buffer labels (and
//! the label log a test reads), and the pipelines captured for `tetradisp shaders --stats`.

use std::sync::atomic::Ordering;
use std::sync::{Mutex, MutexGuard};

use ash::vk;

use crate::gpu::Device;

/// A copy of the command-buffer labels, kept only while a test asks for it.
#[derive(Default)]
pub(crate) struct LabelLog {
    on: std::sync::atomic::AtomicBool,
    labels: Mutex<Vec<String>>,
}

impl LabelLog {
    fn lock(&self) -> MutexGuard<'_, Vec<String>> {
        self.labels.lock().unwrap_or_else(|e| e.into_inner())
    }
    fn note(&self, label: impl FnOnce() -> String) {
        if self.on.load(Ordering::Relaxed) {
            self.lock().push(label());
        }
    }
}

impl Device {
    /// Gives an object a name that capture tools (RenderDoc, Nsight) and validation show.
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(du) = &self.debug_utils else { return };
        let name = std::ffi::CString::new(name).unwrap_or_default();
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // SAFETY: `handle` is a live object of this device; naming is advisory.
        unsafe {
            let _ = du.set_debug_utils_object_name(&info);
        }
    }

    /// Opens a debug label region in a command buffer (shown as a pass in capture tools).
    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        self.labels.note(|| format!("begin {name}"));
        let Some(du) = &self.debug_utils else { return };
        let name = std::ffi::CString::new(name).unwrap_or_default();
        let label = vk::DebugUtilsLabelEXT::default()
            .label_name(&name)
            .color([0.3, 0.6, 0.9, 1.0]);
        // SAFETY: `cmd` is in the recording state (callers only label while recording).
        unsafe { du.cmd_begin_debug_utils_label(cmd, &label) };
    }

    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        self.labels.note(|| "end".to_string());
        let Some(du) = &self.debug_utils else { return };
        // SAFETY: paired with `begin_label` on the same recording command buffer.
        unsafe { du.cmd_end_debug_utils_label(cmd) };
    }

    /// Starts (or stops) keeping a copy of every label recorded from now on ("begin NAME",
    /// "end"): how a test sees what a capture tool would show.
    pub fn log_labels(&self, on: bool) {
        self.labels.on.store(on, Ordering::Relaxed);
    }

    /// The labels kept since `log_labels(true)`, in recording order.
    pub fn take_labels(&self) -> Vec<String> {
        std::mem::take(&mut *self.labels.lock())
    }

    /// From now on, pipelines are created with their executables' statistics and internal
    /// representations captured (where VK_KHR_pipeline_executable_properties is enabled) and
    /// listed for [`Self::captured_pipelines`].
    pub fn capture_executables(&self) {
        *self.captured.lock().unwrap_or_else(|e| e.into_inner()) = Some(Vec::new());
    }

    /// The pipeline-creation flags that capture requires (empty when not capturing).
    pub fn pipeline_capture_flags(&self) -> vk::PipelineCreateFlags {
        let capturing = self
            .captured
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .is_some();
        if capturing && self.executable_properties.is_some() {
            vk::PipelineCreateFlags::CAPTURE_STATISTICS_KHR
                | vk::PipelineCreateFlags::CAPTURE_INTERNAL_REPRESENTATIONS_KHR
        } else {
            vk::PipelineCreateFlags::empty()
        }
    }

    pub(crate) fn note_pipeline(&self, pipeline: vk::Pipeline, name: &str) {
        if let Some(list) = self
            .captured
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .as_mut()
        {
            list.push((name.to_string(), pipeline));
        }
    }

    /// Pipelines created since `capture_executables` (names and handles; the handles are
    /// valid only while their owners live).
    pub fn captured_pipelines(&self) -> Vec<(String, vk::Pipeline)> {
        self.captured
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
            .unwrap_or_default()
    }
}
