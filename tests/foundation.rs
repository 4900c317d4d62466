//! Foundation: the plain mesh end to end on lavapipe with validation on.

mod common;

use ash::vk;
use tetradisp::gpu::timing::FrameReport;
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::mesh::MeshRenderer;
use tetradisp::render::FrameView;
use tetradisp::scene::{generators, Camera, Light};

const SIZE: u32 = 64;

/// A 2×2 quad at y = 0 seen straight down from height 2 with a 90° fov: its edges project to
/// NDC ±0.5, i.e. exactly onto pixel boundaries 16 and 48, so pixels 16..48 × 16..48 are
/// covered (1024) and no pixel centre lies within 0.5 px of an edge.
fn top_view() -> FrameView {
    FrameView {
        camera: Camera {
            eye: [0.0, 2.0, 0.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 0.0, -1.0],
            fov_y_deg: 90.0,
            near: 0.01,
            far: 100.0,
        },
        light: Light {
            direction: [0.0, 1.0, 0.0],
            color: [1.0, 1.0, 1.0],
            ambient: 0.2,
            diffuse: 0.5,
            specular: 0.0,
            shininess: 1.0,
            albedo: [0.6, 0.4, 0.2],
        },
        width: SIZE,
        height: SIZE,
        scale: 0.0,
        samples: tetradisp::scene::Samples::Fixed(4),
        max_step: 1.0,
        max_samples: 64,
        secant_steps: 0,
        entry_tolerance: 1e-3,
        texture_uv: None,
    }
}

fn srgb8(linear: f32) -> u8 {
    let s = if linear <= 0.003_130_8 {
        linear * 12.92
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

#[test]
fn quad_has_exact_coverage_colour_and_depth() {
    let t = common::gpu();
    {
        let view = top_view();
        let mut frames = FrameLoop::new(&t.device, SIZE, SIZE).unwrap();
        let mut renderer =
            MeshRenderer::new(&t.device, &frames.ring, &generators::plane([2.0, 2.0], 1)).unwrap();
        let out = frames.render_one(&mut renderer, &view).unwrap();

        // n·l = 1 everywhere and no specular: linear colour = albedo · (ambient + diffuse).
        let expected: Vec<u8> = view
            .light
            .albedo
            .iter()
            .map(|&a| srgb8(a * (0.2 + 0.5)))
            .collect();
        // The expected images, for the failure message: the quad's colour and depth 2 on
        // pixels 16..48 of both axes, background elsewhere.
        let quad = |x: u32, y: u32| (16..48).contains(&x) && (16..48).contains(&y);
        let expected_color = image::RgbaImage::from_fn(SIZE, SIZE, |x, y| {
            if quad(x, y) {
                image::Rgba([expected[0], expected[1], expected[2], 255])
            } else {
                image::Rgba([0, 0, 0, 0])
            }
        });
        let expected_depth: Vec<f32> = (0..SIZE * SIZE)
            .map(|i| {
                if quad(i % SIZE, i / SIZE) {
                    2.0
                } else {
                    f32::INFINITY
                }
            })
            .collect();
        let saved = || {
            format!(
                "{}{}",
                common::save_color_failure(
                    "quad_has_exact_coverage_colour_and_depth/color",
                    &out.color,
                    &expected_color
                ),
                common::save_depth_failure(
                    "quad_has_exact_coverage_colour_and_depth/depth",
                    SIZE,
                    SIZE,
                    &out.depth,
                    &expected_depth
                )
            )
        };
        let mut covered = 0;
        for (x, y, p) in out.color.enumerate_pixels() {
            let inside = quad(x, y);
            let depth = out.depth[(y * SIZE + x) as usize];
            if inside {
                covered += 1;
                // ±1: the spec lets the linear→sRGB conversion of an 8-bit attachment round
                // either way (it need only be within 1 ULP of the exact value).
                for c in 0..3 {
                    assert!(
                        (p[c] as i32 - expected[c] as i32).abs() <= 1,
                        "pixel {x},{y} channel {c}: {} vs {}{}",
                        p[c],
                        expected[c],
                        saved()
                    );
                }
                assert_eq!(p[3], 255, "pixel {x},{y}: alpha{}", saved());
                // The plane is at view depth 2 exactly. Reverse-Z float depth d ≈ n/z keeps
                // relative precision ~1e-7 per operation; the projection, interpolation and
                // inversion take a few dozen roundings, so 1e-5 relative is a safe bound.
                assert!(
                    (depth - 2.0).abs() <= 2.0 * 1e-5,
                    "pixel {x},{y}: depth {depth}{}",
                    saved()
                );
            } else {
                assert_eq!(
                    p.0,
                    [0, 0, 0, 0],
                    "pixel {x},{y} outside the quad was drawn{}",
                    saved()
                );
                assert!(
                    depth.is_infinite(),
                    "pixel {x},{y} outside has depth {depth}{}",
                    saved()
                );
            }
        }
        assert_eq!(covered, 1024);
        let stats = out
            .report
            .pass_stats("draw")
            .expect("pipeline statistics on lavapipe");
        assert_eq!(stats.input_assembly_vertices, 6);
        assert_eq!(stats.input_assembly_primitives, 2);
        assert!(
            stats.fragment_shader_invocations >= covered,
            "fs {} < covered {covered}",
            stats.fragment_shader_invocations
        );
    }
    t.finish();
}

fn check_report(r: &FrameReport) {
    assert!(r.gpu_timing);
    let frame = r.gpu_ms("frame").expect("frame scope");
    let draw = r.gpu_ms("draw").expect("draw scope");
    assert!(
        frame > 0.0 && draw > 0.0,
        "frame {frame} ms, draw {draw} ms"
    );
    assert!(
        draw <= frame,
        "a nested scope cannot outlast its parent: draw {draw} > frame {frame}"
    );
    assert!(
        r.gpu_begin_ms.windows(2).all(|w| w[0] <= w[1]),
        "timestamps decrease: {:?}",
        r.gpu_begin_ms
    );
    assert!(r.cpu_ms("frame").unwrap() > 0.0);
    assert!(r.submit_to_fence_ms > 0.0);
}

#[test]
fn hundred_frames_in_flight_report_sane_timings() {
    let t = common::gpu();
    {
        let view = top_view();
        let mut frames = FrameLoop::new(&t.device, SIZE, SIZE).unwrap();
        let mut renderer =
            MeshRenderer::new(&t.device, &frames.ring, &generators::plane([2.0, 2.0], 8)).unwrap();
        let reports = frames.run(&mut renderer, &view, 0, 100).unwrap();
        assert_eq!(reports.len(), 100);
        for (i, r) in reports.iter().enumerate() {
            assert_eq!(r.frame, i as u64);
            check_report(r);
            let s = r.pass_stats("draw").unwrap();
            assert_eq!(s.input_assembly_primitives, 128);
        }
        let json = serde_json::to_string(&reports[0]).unwrap();
        assert!(json.contains("\"fragment_shader_invocations\""));
        assert!(reports[0]
            .to_string()
            .starts_with("frame 0 | cpu ms: frame"));
    }
    t.finish();
}

#[test]
fn collector_sees_a_deliberate_validation_error() {
    let t = common::gpu();
    // Usage 0 violates VUID-VkBufferCreateInfo-usage-requiredbitmask.
    let info = vk::BufferCreateInfo::default()
        .size(64)
        .usage(vk::BufferUsageFlags::empty());
    // SAFETY: deliberately invalid create info; lavapipe creates it anyway and we destroy it.
    unsafe {
        if let Ok(b) = t.device.raw.create_buffer(&info, None) {
            t.device.raw.destroy_buffer(b, None);
        }
    }
    let seen = t.log.take();
    assert!(
        seen.iter().any(
            |m| m.severity == vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                && m.text.contains("usage")
        ),
        "the collector missed the error: {seen:?}"
    );
    t.finish();
}

#[test]
fn lavapipe_timestamps_are_nanoseconds_with_64_bits() {
    let t = common::gpu();
    let info = &t.device.info;
    if info.driver_name.contains("llvmpipe") || info.name.contains("llvmpipe") {
        assert_eq!(info.timestamp_period, 1.0);
        assert_eq!(info.timestamp_valid_bits, 64);
        assert!(info.pipeline_statistics);
    } else {
        assert!(
            info.timestamp_valid_bits > 0,
            "{} has no timestamps",
            info.name
        );
    }
    t.finish();
}
