//! The ray cast's instruments (glsl/include/instrument.glsl): a heat map of fragment
//! invocations and samples per pixel, and the pixel probe that records every fragment on one
//! pixel's ray. Both write one host-visible storage buffer (set 2, binding 3) from one
//! specialisation of the ray-cast shader, cleared at the start of each frame and read after
//! the frame retired: what the driver really ran, not a CPU re-implementation of the shader.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::memory::{memory_barrier, Buffer};
use crate::gpu::{Device, GpuError};
use crate::render::core::pipelines::InstrumentKey;

// Mirrors of glsl/include/instrument.glsl (the probe test reads records the GPU wrote, so a
// mismatch shows as garbage there).
pub const PROBE_HEADER_WORDS: usize = 4;
pub const PROBE_RECORD_WORDS: usize = 144;
pub const PROBE_MAX_RECORDS: usize = 256;
pub const PROBE_MAX_SAMPLES: usize = 64;
pub const PROBE_EARLY_OUT: u32 = 1;
pub const PROBE_HIT: u32 = 2;
pub const PROBE_FLAT: u32 = 4;
pub const PROBE_SMOOTH: u32 = 8;
pub const PROBE_NEAR: u32 = 16;
pub const PROBE_EXACT: u32 = 32;
pub const PROBE_OUTSIDE: u32 = 64;

/// What the ray cast records.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Instrument {
    /// Per pixel: fragment invocations, samples taken, cell-pyramid fetches and hits
    /// written ([`HEATMAP_PLANES`] W×H count images).
    Heatmap,
    /// Every fragment of pixel (x, y), framebuffer coordinates, row 0 at the top.
    Probe { x: u32, y: u32 },
}

impl Instrument {
    pub fn key(&self) -> InstrumentKey {
        match *self {
            Instrument::Heatmap => InstrumentKey {
                kind: 1,
                probe: (-1, -1),
            },
            Instrument::Probe { x, y } => InstrumentKey {
                kind: 2,
                probe: (x as i32, y as i32),
            },
        }
    }

    fn words(&self, width: u32, height: u32) -> usize {
        match self {
            Instrument::Heatmap => HEATMAP_PLANES * width as usize * height as usize,
            Instrument::Probe { .. } => PROBE_HEADER_WORDS + PROBE_MAX_RECORDS * PROBE_RECORD_WORDS,
        }
    }
}

/// The heat map's count images, in buffer order (glsl/include/instrument.glsl): fragments,
/// samples, cell-pyramid fetches, hits.
pub const HEATMAP_PLANES: usize = 4;

/// The instruments' buffer and what it was made for.
pub struct InstrumentBuffer {
    pub instrument: Instrument,
    buffer: Buffer,
    width: u32,
    height: u32,
}

impl InstrumentBuffer {
    pub fn new(
        device: &Arc<Device>,
        instrument: Instrument,
        width: u32,
        height: u32,
    ) -> Result<Self, GpuError> {
        let bytes = instrument.words(width, height) as u64 * 4;
        device.check_budget(bytes, "the instrument buffer")?;
        let buffer = Buffer::new(
            device,
            bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
            match instrument {
                Instrument::Heatmap => "heat-map counts",
                Instrument::Probe { .. } => "pixel-probe records",
            },
        )?;
        Ok(Self {
            instrument,
            buffer,
            width,
            height,
        })
    }

    pub fn raw(&self) -> vk::Buffer {
        self.buffer.raw()
    }

    /// Before the ray cast (outside rendering): zero the buffer after whatever an earlier
    /// frame's shaders or the host did with it, and make the zeros visible to the shaders.
    pub fn record_clear(&self, device: &Device, cmd: vk::CommandBuffer) {
        memory_barrier(
            device,
            cmd,
            (
                vk::PipelineStageFlags2::FRAGMENT_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_WRITE | vk::AccessFlags2::SHADER_STORAGE_READ,
            ),
            (
                vk::PipelineStageFlags2::ALL_TRANSFER,
                vk::AccessFlags2::TRANSFER_WRITE,
            ),
        );
        // SAFETY: `cmd` is recording outside a render pass instance; the buffer is owned by
        // this renderer and lives past the frame (dropping it defers its destruction).
        unsafe {
            device
                .raw
                .cmd_fill_buffer(cmd, self.buffer.raw(), 0, vk::WHOLE_SIZE, 0)
        };
        memory_barrier(
            device,
            cmd,
            (
                vk::PipelineStageFlags2::ALL_TRANSFER,
                vk::AccessFlags2::TRANSFER_WRITE,
            ),
            (
                vk::PipelineStageFlags2::FRAGMENT_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_WRITE | vk::AccessFlags2::SHADER_STORAGE_READ,
            ),
        );
    }

    /// After the ray cast (outside rendering): the shaders' writes visible to the host.
    pub fn record_host_visible(&self, device: &Device, cmd: vk::CommandBuffer) {
        memory_barrier(
            device,
            cmd,
            (
                vk::PipelineStageFlags2::FRAGMENT_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_WRITE,
            ),
            (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
        );
    }

    /// The buffer's words. Call only when the last frame that used it has retired.
    pub fn words(&self) -> Vec<u32> {
        let bytes = self.buffer.mapped().unwrap_or(&[]);
        bytemuck::pod_collect_to_vec(bytes)
    }

    /// Heat map: (fragment invocations, samples) per pixel, row 0 at the top.
    pub fn heatmap(&self) -> Option<(Vec<u32>, Vec<u32>)> {
        Some((self.heatmap_plane(0)?, self.heatmap_plane(1)?))
    }

    /// Heat map: cell-pyramid fetches per pixel (the exact walk's nodes, the slab's air
    /// skip), row 0 at the top: texel reads that are not height samples.
    pub fn pyramid_fetches(&self) -> Option<Vec<u32>> {
        self.heatmap_plane(2)
    }

    /// Heat map: fragments per pixel that wrote a hit, row 0 at the top. Above 1 on a pixel
    /// is shading overdraw: what shading in the ray cast would pay for and the deferred
    /// resolve does not.
    pub fn hits(&self) -> Option<Vec<u32>> {
        self.heatmap_plane(3)
    }

    /// Count image `k` of [`HEATMAP_PLANES`], copied out of the mapped buffer alone (the
    /// viewer reads the heat map every frame it shows one).
    fn heatmap_plane(&self, k: usize) -> Option<Vec<u32>> {
        if self.instrument != Instrument::Heatmap {
            return None;
        }
        let bytes = self.buffer.mapped()?;
        let plane = 4 * self.width as usize * self.height as usize;
        (bytes.len() >= HEATMAP_PLANES * plane)
            .then(|| bytemuck::pod_collect_to_vec(&bytes[k * plane..(k + 1) * plane]))
    }

    /// Probe: the fragments that reached the probed pixel (in the order they recorded), and
    /// how many there were in all (more than the records when the buffer was full).
    pub fn probe(&self) -> Option<(Vec<ProbeRecord>, usize)> {
        if !matches!(self.instrument, Instrument::Probe { .. }) {
            return None;
        }
        Some(parse_probe(&self.words()))
    }
}

/// One fragment the probe saw.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ProbeRecord {
    /// `Shell::tet_id` of the tetrahedron (3 × prism + its place in the prism's split).
    pub tetrahedron: u32,
    pub flags: u32,
    /// Samples taken (cells solved under the exact intersection).
    pub samples: u32,
    /// Hit parameter on the front→back segment, −1 on a miss.
    pub t: f32,
    /// Front and back points: (u, v, h, view depth).
    pub front: [f32; 4],
    pub back: [f32; 4],
    /// Reverse-Z depth written (0 when nothing was), and the front point's.
    pub depth: f32,
    pub front_depth: f32,
    /// (t, f) per sample recorded: f = side · (h − D), ≤ 0 where the ray crossed the surface.
    pub sample_values: Vec<[f32; 2]>,
}

impl ProbeRecord {
    pub fn has(&self, flag: u32) -> bool {
        self.flags & flag != 0
    }
    pub fn prism(&self) -> u32 {
        self.tetrahedron / 3
    }
}

/// Decodes the probe buffer (layout: glsl/include/instrument.glsl).
pub fn parse_probe(words: &[u32]) -> (Vec<ProbeRecord>, usize) {
    let total = words.first().copied().unwrap_or(0) as usize;
    let f = |w: u32| f32::from_bits(w);
    let records = (0..total.min(PROBE_MAX_RECORDS))
        .filter_map(|k| {
            let at = PROBE_HEADER_WORDS + k * PROBE_RECORD_WORDS;
            let r = words.get(at..at + PROBE_RECORD_WORDS)?;
            let samples = r[2];
            let kept = (samples as usize).min(PROBE_MAX_SAMPLES);
            Some(ProbeRecord {
                tetrahedron: r[0],
                flags: r[1],
                samples,
                t: f(r[3]),
                front: [f(r[4]), f(r[5]), f(r[6]), f(r[7])],
                back: [f(r[8]), f(r[9]), f(r[10]), f(r[11])],
                depth: f(r[12]),
                front_depth: f(r[13]),
                sample_values: (0..kept)
                    .map(|i| [f(r[16 + 2 * i]), f(r[17 + 2 * i])])
                    .collect(),
            })
        })
        .collect();
    (records, total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probe_records_decode_from_their_word_layout() {
        let mut w = vec![0u32; PROBE_HEADER_WORDS + 2 * PROBE_RECORD_WORDS];
        w[0] = 2;
        let r = PROBE_HEADER_WORDS + PROBE_RECORD_WORDS;
        w[r] = 3 * 7 + 2;
        w[r + 1] = PROBE_HIT | PROBE_FLAT;
        w[r + 2] = 2;
        w[r + 3] = 0.25f32.to_bits();
        w[r + 7] = 5.0f32.to_bits();
        w[r + 12] = 0.5f32.to_bits();
        w[r + 16] = 1.0f32.to_bits();
        w[r + 19] = (-0.5f32).to_bits();
        let (records, total) = parse_probe(&w);
        assert_eq!(total, 2);
        let p = &records[1];
        assert_eq!((p.tetrahedron, p.prism()), (23, 7));
        assert!(p.has(PROBE_HIT) && p.has(PROBE_FLAT) && !p.has(PROBE_NEAR));
        assert_eq!((p.t, p.front[3], p.depth), (0.25, 5.0, 0.5));
        assert_eq!(p.sample_values, vec![[1.0, 0.0], [0.0, -0.5]]);
        // A count past the buffer's records keeps the records there are.
        w[0] = 1000;
        assert_eq!(parse_probe(&w).0.len(), 2);
    }
}
