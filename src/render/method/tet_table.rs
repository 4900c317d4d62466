//! The per-tetrahedron table (set 2, binding 0) that the near-plane paths read
//! (glsl/tetra_near.frag, glsl/traverse.frag): each tetrahedron's face planes, its affine
//! world → texture map, and its shading frame as affine maps world → ∇u, ∇v. 240 bytes
//! a tetrahedron, so only the methods that cast through single tetrahedra build it (tetra,
//! tetra-gpu, traverse); pom, tess, prism and the ceiling do not.

use std::sync::Arc;

use ash::vk;
use glam::{DMat4, DVec4};

use crate::gpu::texel_buffer::TexelBuffer;
use crate::gpu::{Device, GpuError};
use crate::layout::{TetData, UNBOUNDED_HEIGHT};
use crate::shell::{tetra, Shell};

/// The table entry of one tetrahedron: an f32 copy of its f64 geometry and shading frame,
/// with its prism, id, flat height and the height range its segments are clipped to
/// (`clip_range`, from `Shell::clip_range`; None: unbounded).
pub fn tet_data(
    shell: &Shell,
    t: &[u32; 4],
    prism: u32,
    id: u32,
    flat: f32,
    clip_range: Option<(f32, f32)>,
) -> TetData {
    let (dmin, dmax) = clip_range.unwrap_or((-UNBOUNDED_HEIGHT, UNBOUNDED_HEIGHT));
    let frames = t.map(|i| shell.frame_of(i));
    let mut d = TetData {
        meta: [prism, flat.to_bits(), dmin.to_bits(), dmax.to_bits()],
        sign_id: [frames[0].sign.to_bits(), id, 0, 0],
        ..Default::default()
    };
    // The vertices' ∇u and ∇v as columns: interpolated by the barycentrics w(x) = bary·(x, 1)
    // they are the affine maps G·bary, evaluated on the GPU as three rows each.
    let columns = |g: fn(&crate::shell::frame::SurfaceFrame) -> glam::Vec3| {
        let c = frames.map(|f| g(f).as_dvec3().extend(0.0));
        DMat4::from_cols(c[0], c[1], c[2], c[3])
    };
    let (gu, gv) = (columns(|f| f.grad_u), columns(|f| f.grad_v));
    // A degenerate tetrahedron has no barycentrics: its frame is vertex 3's, as the weights
    // (0, 0, 0, 1) would give.
    let mut rows_u = DMat4::from_cols(DVec4::ZERO, DVec4::ZERO, DVec4::ZERO, gu.col(3));
    let mut rows_v = DMat4::from_cols(DVec4::ZERO, DVec4::ZERO, DVec4::ZERO, gv.col(3));
    if let Some(g) = tetra::geometry(&shell.vertices, t) {
        for (m, p) in g.planes.iter().enumerate() {
            d.planes[m] = p.as_vec4().into();
        }
        rows_u = gu * g.bary;
        rows_v = gv * g.bary;
        let tex = g.tex.transpose();
        for r in 0..3 {
            d.tex_rows[r] = tex.col(r).as_vec4().into();
        }
    }
    let (rows_u, rows_v) = (rows_u.transpose(), rows_v.transpose());
    for r in 0..3 {
        d.grad_u_rows[r] = rows_u.col(r).as_vec4().into();
        d.grad_v_rows[r] = rows_v.col(r).as_vec4().into();
    }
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
