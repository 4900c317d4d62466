//! The smooth-shell geometric reference: the continuous displaced surface
//! P(b) + s·N(b)·D(uv(b)) (b barycentric, N interpolated and normalised), tessellated finely
//! and rasterised as a plain mesh. Its difference to the exact tetrahedral reference is the
//! tetrahedral mapping's own distortion (zero on a flat plane, where that map is affine).
//!
//! How fine: each base triangle is cut into k² sub-triangles with k chosen so that a
//! sub-triangle edge spans at most a = 1/2 texel of the height map. The bilinear map is
//! smooth inside a cell (only its twist t00 − t10 − t01 + t11 curves it, by at most
//! |twist|·a²/4 off a plane) and kinks across cell boundaries, where its slope jumps by the
//! map's second difference J; a piece of size a straddling a kink deviates from its linear
//! interpolation by at most J·a/4. So the tessellation errs by at most J/8 + |twist|/16 in
//! height units — an eighth of the height change between neighbouring texels, below the
//! texel spacing that the GPU renderer itself resolves.

use glam::{Vec2, Vec3};

use crate::scene::heightmap::HeightMap;
use crate::scene::mesh::{angle_weighted_normals, Mesh};

/// Sub-triangles per base-triangle edge for `max_texel_span` texels per sub-edge.
pub fn subdivisions_for(mesh: &Mesh, heights: &HeightMap, max_texel_span: f32) -> Vec<u32> {
    let (w, h) = (heights.width as f32, heights.height as f32);
    mesh.triangles
        .iter()
        .map(|t| {
            let uv = t.map(|i| mesh.uvs[i as usize] * Vec2::new(w, h));
            let longest = (uv[1] - uv[0])
                .length()
                .max((uv[2] - uv[1]).length())
                .max((uv[0] - uv[2]).length());
            ((longest / max_texel_span).ceil() as u32).clamp(1, 512)
        })
        .collect()
}

/// The displaced surface as a fine mesh (welded within each base triangle; shading normals
/// from the fine geometry).
pub fn tessellate(mesh: &Mesh, heights: &HeightMap, scale: f32, max_texel_span: f32) -> Mesh {
    let ks = subdivisions_for(mesh, heights, max_texel_span);
    let mut out = Mesh::default();
    for (t, &k) in mesh.triangles.iter().zip(&ks) {
        let [a, b, c] = t.map(|i| i as usize);
        // Row j has k + 1 − j vertices.
        let mut row_start = Vec::with_capacity(k as usize + 1);
        for j in 0..=k {
            row_start.push(out.positions.len() as u32);
            for i in 0..=(k - j) {
                let (wb, wc) = (i as f32 / k as f32, j as f32 / k as f32);
                let wa = 1.0 - wb - wc;
                let p = mesh.positions[a] * wa + mesh.positions[b] * wb + mesh.positions[c] * wc;
                let n = (mesh.normals[a] * wa + mesh.normals[b] * wb + mesh.normals[c] * wc)
                    .normalize_or(Vec3::Y);
                let uv = mesh.uvs[a] * wa + mesh.uvs[b] * wb + mesh.uvs[c] * wc;
                out.positions
                    .push(p + n * (scale * heights.sample(uv.x, uv.y)));
                out.uvs.push(uv);
            }
        }
        for j in 0..k {
            for i in 0..(k - j) {
                let v00 = row_start[j as usize] + i;
                let v10 = v00 + 1;
                let v01 = row_start[j as usize + 1] + i;
                out.triangles.push([v00, v10, v01]);
                if i + 1 < k - j {
                    out.triangles.push([v10, v01 + 1, v01]);
                }
            }
        }
    }
    out.weld = (0..out.positions.len() as u32).collect();
    out.normals = angle_weighted_normals(&out.positions, &out.triangles, &out.weld);
    out
}

/// The smooth-shell reference of `scene` from each view: the displaced surface tessellated
/// below half a texel and rasterised as a plain mesh (DESIGN §6: the target of `tess` and of
/// the smooth mapping, and the "true surface" for every mode).
pub fn render_views(
    device: &std::sync::Arc<crate::gpu::Device>,
    scene: &crate::scene::Scene,
    views: &[crate::render::FrameView],
) -> crate::Result<Vec<crate::render::frame_loop::RenderOutput>> {
    let Some(heights) = scene.heights.as_ref() else {
        return Err(crate::Error::input(format!(
            "scene {} has no displacement",
            scene.name
        )));
    };
    let Some(first) = views.first() else {
        return Ok(Vec::new());
    };
    let fine = tessellate(&scene.mesh, heights, scene.scale(), 0.5);
    let mut frames = crate::render::frame_loop::FrameLoop::new(device, first.width, first.height)?;
    let mut mesh = crate::render::mesh::MeshRenderer::new(device, &frames.ring, &fine)?;
    frames.render_many(&mut mesh, views)
}
