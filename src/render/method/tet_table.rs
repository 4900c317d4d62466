//! The per-tetrahedron table (set 2, binding 0) that the near-plane paths read
//! (glsl/tetra_near.frag, glsl/traverse.frag): each tetrahedron's face planes, its affine
//! world → texture and world → barycentric maps, and its vertices' shading frames. 304 bytes
//! a tetrahedron, so only the methods that cast through single tetrahedra build it (tetra,
//! tetra-gpu, traverse); pom, tess, prism and the ceiling do not.

use std::sync::Arc;

use ash::vk;

use crate::gpu::texel_buffer::TexelBuffer;
use crate::gpu::{Device, GpuError};
use crate::layout::{TetData, UNBOUNDED_HEIGHT};
use crate::shell::{tetra, Shell};

/// The near-plane path's table entry of one tetrahedron (f32 copy of its f64 geometry and
/// the shading frames of its four vertices).
pub fn tet_data(
    shell: &Shell,
    t: &[u32; 4],
    prism: u32,
    id: u32,
    flat: f32,
    clip_range: Option<(f32, f32)>,
) -> TetData {
    let (dmin, dmax) = clip_range.unwrap_or((-UNBOUNDED_HEIGHT, UNBOUNDED_HEIGHT));
    let mut d = TetData {
        meta: [prism, flat.to_bits(), dmin.to_bits(), dmax.to_bits()],
        ..Default::default()
    };
    if let Some(g) = tetra::geometry(&shell.vertices, t) {
        for (m, p) in g.planes.iter().enumerate() {
            d.planes[m] = p.as_vec4().into();
        }
        let (tex, bary) = (g.tex.transpose(), g.bary.transpose());
        for r in 0..3 {
            d.tex_rows[r] = tex.col(r).as_vec4().into();
            d.bary_rows[r] = bary.col(r).as_vec4().into();
        }
    }
    for (k, &i) in t.iter().enumerate() {
        let f = shell.frame_of(i);
        d.grad_u[k] = f.grad_u.extend(f.sign).into();
        d.grad_v[k] = f.grad_v.extend(0.0).into();
    }
    d.grad_v[0][3] = f32::from_bits(id);
    d
}

/// The table on the device.
pub struct TetTable {
    table: TexelBuffer,
}

impl TetTable {
    /// `height_clip`: the growth of the clip ranges (`RenderOptions::height_clip_inflate`).
    pub fn new(
        device: &Arc<Device>,
        shell: &Shell,
        height_clip: Option<f32>,
    ) -> Result<Self, GpuError> {
        let _span = crate::trace::span("build: tetrahedron table");
        let table: Vec<TetData> = shell
            .tetrahedra
            .iter()
            .zip(shell.prism_of.iter().zip(&shell.tet_id))
            .enumerate()
            .map(|(ti, (t, (&p, &id)))| {
                let flat = shell.flat.get(ti).copied().unwrap_or(-1.0);
                tet_data(
                    shell,
                    t,
                    p,
                    id,
                    flat,
                    shell.clip_range(p as usize, height_clip),
                )
            })
            .collect();
        Ok(Self {
            table: TexelBuffer::with_data(
                device,
                bytemuck::cast_slice(&table),
                "tetrahedron table",
            )?,
        })
    }

    pub fn view(&self) -> vk::BufferView {
        self.table.view()
    }

    /// Bytes of the table for a shell of `tetrahedra`, for the budget check before it is
    /// built.
    pub fn bytes(tetrahedra: usize) -> u64 {
        tetrahedra as u64 * std::mem::size_of::<TetData>() as u64
    }
}
