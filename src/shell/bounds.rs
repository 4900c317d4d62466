//! Per-vertex tight height bounds (DESIGN §1): hmin/hmax at each vertex from the min–max
//! pyramid over the uv footprint of every incident triangle, per welded id so that seam
//! duplicates agree and neighbouring prisms share their side faces exactly.

use crate::scene::heightmap::HeightMap;
use crate::scene::Mesh;

/// How far every bound lies beyond the surface it bounds, in height units. The bounds are
/// exact for the surface the GPU samples (the bilinear filter returns a convex combination
/// of the four texels around the sample, whatever its weight quantisation, and those texels
/// lie in the footprint's support), but a bound that equals the surface leaves its
/// intersection to rounding: where the map is flat at a triangle's minimum (the crater DEM's
/// lake, D = hmin over a whole region) the bottom face of the shell *is* the surface, and
/// the rasteriser's f32 interpolation of h puts the last sample a little above D: the ray
/// leaves through the bottom with no sign change, a hole. The interpolation error is not
/// ulps of h: on projected-tetrahedron triangles next to a silhouette (a thick vertex close
/// to an edge) the attribute gradients are large, and with a margin of 1e-4 two crossings
/// 1e-4 below the last sample were still missed in 50 views × 500² (tests/pinholes.rs).
/// 1e-3, the entry tolerance, gives both ends of a segment the same slack; at the presets'
/// scales (s ≤ 0.3) it adds ≤ 3e-4 world units of shell, no visible cost.
pub const BOUND_MARGIN: f32 = 1e-3;

/// (hmin, hmax) per mesh vertex.
///
/// Conservative for the linear interpolation used inside a prism: for a point with
/// barycentrics b in triangle T, Σ bᵢ·hminᵢ ≤ min over T's footprint ≤ D, because every
/// hminᵢ is a minimum over a set that includes T's footprint (likewise for hmax); and
/// strictly so, by [`BOUND_MARGIN`].
pub fn tight_bounds(mesh: &Mesh, heights: &HeightMap, min_thickness: f32) -> Vec<(f32, f32)> {
    let pyramid = heights.min_max_pyramid();
    let ids = crate::scene::mesh::weld_count(&mesh.weld);
    let mut per_id = vec![(f32::INFINITY, f32::NEG_INFINITY); ids];
    for t in &mesh.triangles {
        let uv = t.map(|i| mesh.uvs[i as usize]);
        // The triangle's uv bounding box contains its footprint (a superset: still conservative).
        let (u0, u1) = (
            uv[0].x.min(uv[1].x).min(uv[2].x),
            uv[0].x.max(uv[1].x).max(uv[2].x),
        );
        let (v0, v1) = (
            uv[0].y.min(uv[1].y).min(uv[2].y),
            uv[0].y.max(uv[1].y).max(uv[2].y),
        );
        let (lo, hi) = pyramid.bilinear_bounds(u0, u1, v0, v1);
        for &i in t {
            let b = &mut per_id[mesh.weld[i as usize] as usize];
            b.0 = b.0.min(lo);
            b.1 = b.1.max(hi);
        }
    }
    mesh.weld
        .iter()
        .map(|&w| {
            let (lo, hi) = per_id[w as usize];
            if !lo.is_finite() {
                return (0.0, 1.0); // vertex on no triangle: irrelevant, keep it harmless
            }
            let (lo, hi) = thicken(lo, hi, min_thickness);
            (lo - BOUND_MARGIN, hi + BOUND_MARGIN)
        })
        .collect()
}

/// Widens [lo, hi] to at least `t` (kept inside [0, 1]) so no tetrahedron is flat where
/// the map is constant.
pub fn thicken(lo: f32, hi: f32, t: f32) -> (f32, f32) {
    if hi - lo >= t {
        return (lo, hi);
    }
    let mid = 0.5 * (lo + hi);
    let (mut a, mut b) = (mid - 0.5 * t, mid + 0.5 * t);
    if a < 0.0 {
        b -= a;
        a = 0.0;
    }
    if b > 1.0 {
        a -= b - 1.0;
        b = 1.0;
    }
    (a.max(0.0), b.min(1.0))
}

/// Widens every vertex's bounds by the largest `bulge` (height units) of the prisms around
/// it, per welded id (seam duplicates keep equal bounds, so side faces stay shared): the
/// smooth mapping's surface then stays inside the tetrahedra.
pub fn widen(mesh: &Mesh, bounds: &mut [(f32, f32)], bulge: &[f32]) {
    let ids = crate::scene::mesh::weld_count(&mesh.weld);
    let mut per_id = vec![0f32; ids];
    for (t, &b) in mesh.triangles.iter().zip(bulge) {
        for &i in t {
            let w = &mut per_id[mesh.weld[i as usize] as usize];
            *w = w.max(b);
        }
    }
    for (b, &w) in bounds.iter_mut().zip(&mesh.weld) {
        let g = per_id[w as usize];
        *b = (b.0 - g, b.1 + g);
    }
}
