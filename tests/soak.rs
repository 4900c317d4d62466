//! The short soak: 1,000 tetrahedral frames with an orbiting camera under validation
//! (synchronisation included); resident memory must stay flat. `tetradisp soak` runs the
//! 10,000-frame version.

mod common;

use tetradisp::diagnose::soak;
use tetradisp::scene::presets;

/// 1 kB per frame: 700× below the leak this guards against (~0.7 MB per frame, issue 9),
/// and above what the allocator's arenas and lazily grown pools add over a run (measured:
/// ~90 bytes per frame over 2,000 frames, i.e. noise of one page now and then).
const MAX_GROWTH_BYTES_PER_FRAME: f64 = 1024.0;

#[test]
fn a_thousand_frames_keep_resident_memory_flat() {
    let t = common::gpu();
    {
        let mut scene = presets::scene("crater").unwrap();
        scene.desc.render.width = 32;
        scene.desc.render.height = 32;
        let r = soak::run(&t.device, &scene, 1000, 5, |_| {}).unwrap();
        eprintln!(
            "RSS {} kB → {} kB over {} frames: {:+.1} bytes/frame",
            r.baseline_kb, r.last_kb, r.frames, r.growth_bytes_per_frame
        );
        assert!(
            r.growth_bytes_per_frame <= MAX_GROWTH_BYTES_PER_FRAME,
            "resident memory grew {:.0} bytes per frame",
            r.growth_bytes_per_frame
        );
    }
    t.finish();
}

/// The measurement can see growth: touching 32 MB raises the reported RSS by about that.
#[test]
fn rss_sees_an_allocation() {
    let before = soak::rss_kb().unwrap();
    let block = vec![1u8; 32 << 20];
    let after = soak::rss_kb().unwrap();
    assert!(block.iter().step_by(4096).all(|&b| b == 1));
    assert!(after >= before + 30 * 1024, "RSS {before} kB → {after} kB");
}
