//! Frame contexts, deferred destruction and leak-free construction, on lavapipe with
//! validation (synchronisation validation included) on.

mod common;

use ash::vk;
use glam::{Quat, Vec3};
use gpu_allocator::MemoryLocation;
use tetradisp::gpu::memory::Buffer;
use tetradisp::gpu::staging::LinearRing;
use tetradisp::gpu::texture::one_shot;
use tetradisp::gpu::GpuError;
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::FrameView;
use tetradisp::render::{RenderOptions, ShellRenderer, UploadMode};
use tetradisp::scene::{presets, Scene};

fn crater(size: u32) -> Scene {
    let mut sc = presets::scene("crater").unwrap();
    sc.desc.render.width = size;
    sc.desc.render.height = size;
    sc
}

fn orbit(view: &FrameView, n: usize) -> Vec<FrameView> {
    let target = Vec3::from(view.camera.target);
    (0..n)
        .map(|k| {
            let q = Quat::from_rotation_y(std::f32::consts::TAU * k as f32 / n as f32);
            let mut v = *view;
            v.camera.eye = (target + q * (Vec3::from(view.camera.eye) - target)).into();
            v
        })
        .collect()
}

/// Synchronisation validation is on: two copies into one buffer without a barrier between
/// them are a write-after-write hazard, and the collector must see it.
#[test]
fn synchronisation_validation_reports_a_missing_barrier() {
    let t = common::gpu();
    {
        let d = &t.device;
        let src = Buffer::new(
            d,
            256,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
            "hazard src",
        )
        .unwrap();
        let dst = Buffer::new(
            d,
            256,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
            "hazard dst",
        )
        .unwrap();
        one_shot(d, "hazard", |cmd| {
            let region = [vk::BufferCopy {
                src_offset: 0,
                dst_offset: 0,
                size: 256,
            }];
            // SAFETY: both buffers are live and large enough; the missing barrier is the point.
            unsafe {
                d.raw.cmd_copy_buffer(cmd, src.raw(), dst.raw(), &region);
                d.raw.cmd_copy_buffer(cmd, src.raw(), dst.raw(), &region);
            }
        })
        .unwrap();
    }
    let seen = t.log.take();
    assert!(
        seen.iter().any(|m| m.id_name.contains("SYNC-HAZARD")),
        "synchronisation validation missed a WRITE_AFTER_WRITE hazard: {seen:?}"
    );
    t.finish();
}

/// Three frames in flight over 100 frames of an orbiting camera, each read back from its
/// own frame context: every depth image equals, bit for bit, a render of the same view
/// with one frame in flight. Frames in flight share nothing but the target, so any
/// missing synchronisation or reused staging memory shows as a difference here (or as a
/// validation message).
#[test]
fn three_frames_in_flight_equal_single_frame_renders() {
    let t = common::gpu();
    {
        let sc = crater(64);
        let views = orbit(&FrameView::from_scene(&sc), 100);
        let opts = RenderOptions {
            upload: UploadMode::Staged,
            ..RenderOptions::for_device(&t.device)
        };
        let mut three = FrameLoop::with_frames_in_flight(&t.device, 64, 64, 3).unwrap();
        let mut r = ShellRenderer::for_scene(&t.device, &three, &sc, opts, false)
            .unwrap()
            .unwrap();
        let pipelined = three.render_many(&mut r, &views).unwrap();
        assert_eq!(pipelined.len(), 100);
        let mut one = FrameLoop::with_frames_in_flight(&t.device, 64, 64, 1).unwrap();
        let mut differing = Vec::new();
        // The first differing frame's images (pipelined, single), for the failure message.
        let mut first_difference = None;
        for (i, (v, p)) in views.iter().zip(&pipelined).enumerate() {
            let single = one.render_one(&mut r, v).unwrap();
            let same = single
                .depth
                .iter()
                .zip(&p.depth)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            if !same {
                differing.push(i);
                if first_difference.is_none() {
                    first_difference = Some((i, p.depth.clone(), single.depth.clone()));
                }
            }
            assert!(
                p.depth.iter().any(|d| d.is_finite()),
                "view {i} sees nothing"
            );
        }
        assert!(
            differing.is_empty(),
            "frames {differing:?} differ{}",
            first_difference
                .as_ref()
                .map_or(String::new(), |(i, pipelined, single)| {
                    common::save_depth_failure(
                        &format!("three_frames_in_flight_equal_single_frame_renders/frame{i}"),
                        64,
                        64,
                        pipelined,
                        single,
                    )
                })
        );
    }
    t.finish();
}

/// Dropping a renderer while its frames run queues its objects behind their fences instead
/// of destroying them at once; they go when the frames retire.
#[test]
fn dropping_a_renderer_in_flight_defers_its_destruction() {
    let t = common::gpu();
    {
        let sc = crater(32);
        let view = FrameView::from_scene(&sc);
        let mut fl = FrameLoop::new(&t.device, 32, 32).unwrap();
        let mut r = ShellRenderer::for_scene(
            &t.device,
            &fl,
            &sc,
            RenderOptions::for_device(&t.device),
            false,
        )
        .unwrap()
        .unwrap();
        assert_eq!(t.device.pending_destruction(), 0);
        fl.frame(&mut r, &view, false).unwrap();
        fl.frame(&mut r, &view, false).unwrap();
        drop(r);
        let pending = t.device.pending_destruction();
        assert!(pending > 10, "only {pending} objects deferred");
        fl.ring.finish().unwrap();
        assert_eq!(
            t.device.pending_destruction(),
            0,
            "retired frames release them"
        );
    }
    t.finish();
}

/// The staging ring grows by adding blocks (memory handed out earlier stays valid), and
/// the next use replaces several blocks by one.
#[test]
fn staging_ring_grows_by_blocks_and_consolidates() {
    let t = common::gpu();
    {
        let mut ring = LinearRing::new(
            &t.device,
            "test ring",
            vk::BufferUsageFlags::VERTEX_BUFFER,
            MemoryLocation::CpuToGpu,
        );
        let (a, pa) = ring.allocate(200_000, 256).unwrap();
        let (b, _) = ring.allocate(200_000, 256).unwrap();
        assert_ne!(
            a.buffer, b.buffer,
            "the second allocation needs a new block"
        );
        assert_eq!(ring.block_count(), 2);
        assert!(pa.is_some(), "host-visible rings give pointers");
        assert_eq!(a.offset % 256, 0);
        ring.rewind().unwrap();
        assert_eq!(ring.block_count(), 1, "consolidated");
        let (c, _) = ring.allocate(300_000, 256).unwrap();
        let (d, _) = ring.allocate(100_000, 256).unwrap();
        assert_eq!(
            c.buffer, d.buffer,
            "the consolidated block holds a whole frame"
        );
        assert_eq!(ring.blocks_created, 3);
    }
    t.finish();
}

/// Counts the fault points `f` passes, then makes each of them fail in turn: every time `f`
/// returns the injected error (nothing panics, nothing is half-built), and at the end the
/// device tears down with zero validation messages (the layer reports every leaked object
/// at vkDestroyDevice) and zero live allocations.
fn inject_every_fault<T>(
    t: &common::GpuTest,
    what: &str,
    mut f: impl FnMut() -> tetradisp::Result<T>,
) -> u64 {
    let before = t.device.fault_points();
    drop(f().unwrap_or_else(|e| panic!("{what} without faults: {e}")));
    let n = t.device.fault_points() - before;
    assert!(n > 0, "{what} passes no fault point");
    for k in 1..=n {
        t.device.inject_failure_at(t.device.fault_points() + k);
        match f() {
            Ok(_) => panic!("{what}: fault {k} of {n} did not fail"),
            Err(tetradisp::Error::Gpu(GpuError::Injected { .. })) => {}
            Err(e) => panic!("{what}: fault {k} of {n} gave another error: {e}"),
        }
    }
    t.device.inject_failure_at(0);
    n
}

#[test]
fn every_constructor_is_leak_free_on_every_error_path() {
    let t = common::gpu();
    {
        let sc = crater(48);
        let view = FrameView::from_scene(&sc);
        let n_loop = inject_every_fault(&t, "frame loop", || FrameLoop::new(&t.device, 48, 48));
        let fl = FrameLoop::new(&t.device, 48, 48).unwrap();
        let wire = RenderOptions {
            wireframe: true,
            ..RenderOptions::for_device(&t.device)
        };
        let n_tetra = inject_every_fault(&t, "tetra renderer", || {
            ShellRenderer::for_scene(&t.device, &fl, &sc, wire, false).map(|r| r.is_some())
        });
        // A first frame creates the staging, scratch and read-back blocks and the pipeline
        // variants built on first use; a fresh loop and renderer each time, so every run
        // passes the same fault points.
        let n_frame = inject_every_fault(&t, "loop + renderer + first frame", || {
            let mut fl = FrameLoop::new(&t.device, 48, 48)?;
            let mut r = ShellRenderer::for_scene(&t.device, &fl, &sc, wire, false)?
                .ok_or_else(|| tetradisp::Error::input("no displacement"))?;
            fl.render_one(&mut r, &view).map(|o| o.depth.len())
        });
        eprintln!("fault points: frame loop {n_loop}, tetra renderer {n_tetra}, loop + renderer + first frame {n_frame}");
        assert!(
            n_tetra >= 20,
            "the tetra renderer passes {n_tetra} fault points"
        );
    }
    assert_eq!(t.device.live_allocations(), 0, "allocations leaked");
    t.finish();
}

/// The leak check above can fail: an object that nobody destroys is reported when the
/// device is destroyed, and a forgotten allocation shows in the allocator's report.
#[test]
fn a_leaked_object_is_reported_at_device_teardown() {
    let t = common::gpu();
    let fence = t.device.create_fence("leaked on purpose").unwrap();
    let buffer = Buffer::new(
        &t.device,
        64,
        vk::BufferUsageFlags::VERTEX_BUFFER,
        MemoryLocation::CpuToGpu,
        "leaked buffer",
    )
    .unwrap();
    assert_eq!(t.device.live_allocations(), 1);
    // Forgetting the owners keeps their Arc<Device>, so tear the device down by hand.
    std::mem::forget(fence);
    std::mem::forget(buffer);
    let seen = t.destroy_device_leaking();
    assert!(
        seen.iter().any(|m| m.text.contains("leaked on purpose")),
        "the layer did not report the leaked fence: {seen:?}"
    );
}

/// Passes every frame to a shell renderer and notes the camera each one was given.
struct CameraSpy<'a> {
    inner: &'a mut ShellRenderer,
    eyes: Vec<[f32; 3]>,
}

impl tetradisp::render::Renderer for CameraSpy<'_> {
    fn name(&self) -> &'static str {
        "camera spy"
    }
    fn prepare(
        &mut self,
        frame: &mut tetradisp::gpu::frames::Frame,
        view: &FrameView,
    ) -> tetradisp::Result<()> {
        self.eyes.push(view.camera.eye);
        self.inner.prepare(frame, view)
    }
    fn record(
        &mut self,
        frame: &mut tetradisp::gpu::frames::Frame,
        target: &tetradisp::gpu::target::OffscreenTarget,
        view: &FrameView,
    ) {
        self.inner.record(frame, target, view)
    }
}

/// A flight (`perf frames --camera-path`): `run_views` gives frame i the view
/// `views[(i − warm-up) mod n]`, so the kept frames start at the flight's first camera and
/// every renderer of a round flies the same cameras; it keeps exactly the last `frames`.
#[test]
fn a_flight_draws_its_views_in_order_from_the_first_kept_frame() {
    let t = common::gpu();
    {
        let sc = crater(32);
        let views = orbit(&FrameView::from_scene(&sc), 3);
        let mut fl = FrameLoop::new(&t.device, 32, 32).unwrap();
        let mut r = ShellRenderer::for_scene(
            &t.device,
            &fl,
            &sc,
            RenderOptions::for_device(&t.device),
            false,
        )
        .unwrap()
        .unwrap();
        let mut spy = CameraSpy {
            inner: &mut r,
            eyes: Vec::new(),
        };
        let reports = fl.run_views(&mut spy, &views, 2, 5).unwrap();
        assert_eq!(reports.len(), 5);
        let expected: Vec<[f32; 3]> = (0..7)
            .map(|i: usize| views[(i + 3 - 2) % 3].camera.eye)
            .collect();
        assert_eq!(spy.eyes, expected);
        assert_ne!(views[0].camera.eye, views[1].camera.eye, "the orbit moves");
    }
    t.finish();
}
