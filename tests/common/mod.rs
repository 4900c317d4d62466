//! Shared test harness: every Vulkan test runs with validation on, and any message fails it.
#![allow(dead_code)]

use std::sync::{Arc, Mutex, MutexGuard};

use tetradisp::gpu::{Device, DeviceOptions, InstanceOptions, MessageLog};
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::tetra::{TetraOptions, TetraRenderer};
use tetradisp::render::FrameView;
use tetradisp::scene::{Scene, SceneDesc};

pub mod sphere;

/// lavapipe spawns its rasteriser threads per device and the machine has 2 cores; running
/// Vulkan tests one at a time keeps them from starving each other.
static GPU_LOCK: Mutex<()> = Mutex::new(());

pub struct GpuTest {
    pub device: Arc<Device>,
    pub log: Arc<MessageLog>,
    _guard: MutexGuard<'static, ()>,
}

/// A validated device. Panics (fails the test) when there is none: "no device" is never a pass.
pub fn gpu() -> GpuTest {
    let guard = GPU_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let options = DeviceOptions {
        instance: InstanceOptions {
            validation: true,
            modes: Vec::new(),
            echo_messages: true,
        },
        device_index: None,
        switches: Default::default(),
    };
    let device = match Device::new(&options) {
        Ok(d) => d,
        Err(e) => panic!("no Vulkan device for the tests: {e}"),
    };
    let log = device.instance.log.clone();
    GpuTest {
        device,
        log,
        _guard: guard,
    }
}

impl GpuTest {
    /// Drops the device (so leak reports at vkDestroyDevice are collected) and asserts that
    /// the validation layer said nothing.
    pub fn finish(self) {
        let GpuTest {
            device,
            log,
            _guard,
        } = self;
        assert_eq!(
            Arc::strong_count(&device),
            1,
            "something still holds the device"
        );
        drop(device);
        let messages = log.messages();
        assert!(
            messages.is_empty(),
            "{} validation messages:\n{}",
            messages.len(),
            messages
                .iter()
                .map(|m| m.to_string())
                .collect::<Vec<_>>()
                .join("\n")
        );
    }

    /// For leak tests: destroys the raw device although objects are still alive, never runs
    /// the Rust owner's teardown (it would destroy the device twice), releases the test lock,
    /// and returns what the layer said.
    pub fn destroy_device_leaking(self) -> Vec<tetradisp::gpu::DebugMessage> {
        let GpuTest {
            device,
            log,
            _guard,
        } = self;
        // SAFETY: the test owns the device and nothing else uses it; destroying it with live
        // children is the deliberate leak the layer must report.
        unsafe {
            let _ = device.raw.device_wait_idle();
            device.raw.destroy_device(None);
        }
        std::mem::forget(device);
        log.take()
    }
}

/// One frame of the tetrahedral renderer (the device's default options) from `view`: its
/// depth, view-axis distance per pixel, +inf where nothing was hit.
pub fn render_depth(t: &GpuTest, scene: &Scene, view: &FrameView) -> Vec<f32> {
    let mut fl = FrameLoop::new(&t.device, view.width, view.height).unwrap();
    let mut r = TetraRenderer::for_scene(
        &t.device,
        &fl,
        scene,
        TetraOptions::for_device(&t.device),
        false,
    )
    .unwrap()
    .expect("the scene has displacement");
    fl.render_one(&mut r, view).unwrap().depth
}

/// A scene from a TOML string (the tests' inline scene files).
pub fn scene(toml: &str) -> Scene {
    SceneDesc::from_toml(toml, "test")
        .unwrap()
        .build("test", std::path::Path::new("."))
        .unwrap()
}
