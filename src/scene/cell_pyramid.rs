//! The maximum mipmap of the height map's bilinear cells (Tevs et al. 2008) for the exact
//! intersection (`--intersect exact`, glsl/include/exact.glsl): level 0 holds, per cell, the
//! minimum and maximum of the four texels its bilinear patch mixes, so the patch lies within
//! them; level k holds them over 2^k × 2^k cells. A ray stretch whose height range misses a
//! node's range cannot meet the surface there and is skipped whole.
//!
//! Cells are indexed in texel space x = u·W − 0.5 shifted by the axis' offset: on a repeating
//! axis cell k spans x ∈ [k, k + 1) and mixes texels k, k + 1 (mod W), W cells in all; on a
//! clamped axis cell k spans x ∈ [k − 1, k) and mixes texels k − 1, k (clamped), cells
//! 0..=W, and the first and last cell extend to infinity (beyond the edge the clamped map is
//! constant along that axis). Clamped axes are padded with copies of the last cell to a
//! multiple of 2^(levels − 1); a repeating axis offers only the levels whose node size
//! divides W, so that nodes wrap with the map.

use crate::scene::heightmap::{HeightMap, Wrap};

/// Largest image side the pyramid may need (maxImageDimension2D of lavapipe and most GPUs).
pub const MAX_SIDE: u32 = 16384;

#[derive(Clone, Debug)]
pub struct CellPyramid {
    /// (width, height, (min, max) per node) per level, level 0 first.
    pub levels: Vec<(u32, u32, Vec<[f32; 2]>)>,
}

/// Cells of one axis (unpadded) and the most levels it allows.
fn axis(n: u32, repeat: bool) -> (u32, u32) {
    if repeat {
        (n, n.trailing_zeros() + 1)
    } else {
        let cells = n + 1;
        (cells, 32 - (cells - 1).leading_zeros() + 1)
    }
}

fn round_up(n: u32, multiple: u32) -> u32 {
    n.div_ceil(multiple) * multiple
}

/// The pyramid's level-0 grid (cells, padded) and its number of levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    pub width: u32,
    pub height: u32,
    pub levels: u32,
}

impl Grid {
    /// The grid a `width`×`height` map with `wrap` gets, or why it cannot be built within
    /// `MAX_SIDE`: decided from the size alone, so memory can be checked before loading.
    pub fn for_map(width: u32, height: u32, wrap: Wrap) -> Result<Self, String> {
        let (ru, rv) = (wrap.repeats_u(), wrap.repeats_v());
        let (cu, lu) = axis(width, ru);
        let (cv, lv) = axis(height, rv);
        let mut levels = lu.min(lv);
        let side = |cells: u32, repeat: bool, levels: u32| {
            if repeat {
                cells
            } else {
                round_up(cells, 1 << (levels - 1))
            }
        };
        // A clamped axis of 2^k texels has 2^k + 1 cells, and padding it to a whole top
        // node doubles the side (a 4096² map: an 8192² grid, 0.7 GB with its levels). The
        // top level may hold many nodes (the shader walks them like any level), so levels
        // are dropped until the padding is at most 1/16 of the side, or 16 cells on small
        // maps: the grid then costs at most (17/16)² ≈ 1.13 × the cells it covers.
        let padded_too_much = |cells: u32, repeat: bool, levels: u32| {
            side(cells, repeat, levels) - cells > (cells / 16).max(16)
        };
        while levels > 1
            && (side(cu, ru, levels) > MAX_SIDE
                || side(cv, rv, levels) > MAX_SIDE
                || padded_too_much(cu, ru, levels)
                || padded_too_much(cv, rv, levels))
        {
            levels -= 1;
        }
        let (w0, h0) = (side(cu, ru, levels), side(cv, rv, levels));
        if w0 > MAX_SIDE || h0 > MAX_SIDE {
            return Err(format!(
                "the exact intersection needs a cell grid of {w0}×{h0} for this \
                 {}×{} map, more than the {MAX_SIDE} a side images allow (a clamped axis has \
                 one cell more than texels)",
                width, height
            ));
        }
        Ok(Grid {
            width: w0,
            height: h0,
            levels,
        })
    }

    /// Bytes of all levels, (min, max) as two f32 per node.
    pub fn bytes(&self) -> u64 {
        (0..self.levels)
            .map(|k| (self.width >> k) as u64 * (self.height >> k) as u64 * 8)
            .sum()
    }
}

impl CellPyramid {
    /// The pyramid of `map`, or why it cannot be built within `MAX_SIDE`.
    pub fn new(map: &HeightMap) -> Result<Self, String> {
        let (ru, rv) = (map.wrap.repeats_u(), map.wrap.repeats_v());
        let Grid {
            width: w0,
            height: h0,
            levels,
        } = Grid::for_map(map.width, map.height, map.wrap)?;
        let (ou, ov) = (i64::from(!ru), i64::from(!rv));
        let mut base = Vec::with_capacity((w0 * h0) as usize);
        for ky in 0..h0 as i64 {
            for kx in 0..w0 as i64 {
                // Padding cells of a clamped axis read clamped texels: copies of the last cell.
                let (i, j) = (kx - ou, ky - ov);
                let t = [
                    map.texel(i, j),
                    map.texel(i + 1, j),
                    map.texel(i, j + 1),
                    map.texel(i + 1, j + 1),
                ];
                let lo = t.iter().copied().fold(f32::INFINITY, f32::min);
                let hi = t.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                base.push([lo, hi]);
            }
        }
        let mut out = Vec::with_capacity(levels as usize);
        let (mut w, mut h, mut prev) = (w0, h0, base);
        for _ in 1..levels {
            let (nw, nh) = (w / 2, h / 2);
            let mut next = Vec::with_capacity((nw * nh) as usize);
            for y in 0..nh {
                for x in 0..nw {
                    let mut m = [f32::INFINITY, f32::NEG_INFINITY];
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let p = prev[((2 * y + dy) * w + 2 * x + dx) as usize];
                        m = [m[0].min(p[0]), m[1].max(p[1])];
                    }
                    next.push(m);
                }
            }
            out.push((w, h, std::mem::replace(&mut prev, next)));
            (w, h) = (nw, nh);
        }
        out.push((w, h, prev));
        Ok(Self { levels: out })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(w: u32, h: u32, wrap: Wrap) -> HeightMap {
        let data = (0..w * h)
            .map(|i| ((i * 2654435761u32) >> 8) as f32 / (1u32 << 24) as f32)
            .collect();
        HeightMap {
            width: w,
            height: h,
            data,
            wrap,
        }
    }

    /// Every node's range is exactly the range of the bilinear patches of the cells it
    /// covers, which the reference computes from the texels directly (cell conventions of
    /// the module comment, wrapped or clamped like the sampler).
    #[test]
    fn nodes_bound_their_cells() {
        for (w, h, wrap) in [
            (13, 7, Wrap::Clamp),
            (16, 8, Wrap::Repeat),
            (16, 5, Wrap::RepeatU),
            (12, 9, Wrap::Repeat),
        ] {
            let m = map(w, h, wrap);
            let p = CellPyramid::new(&m).expect("small map");
            let (ou, ov) = (i64::from(!wrap.repeats_u()), i64::from(!wrap.repeats_v()));
            for (level, (lw, lh, nodes)) in p.levels.iter().enumerate() {
                let size = 1i64 << level;
                for ny in 0..*lh as i64 {
                    for nx in 0..*lw as i64 {
                        let mut want = [f32::INFINITY, f32::NEG_INFINITY];
                        for ky in ny * size..(ny + 1) * size {
                            for kx in nx * size..(nx + 1) * size {
                                for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                                    let t = m.texel(kx - ou + di, ky - ov + dj);
                                    want = [want[0].min(t), want[1].max(t)];
                                }
                            }
                        }
                        assert_eq!(nodes[(ny * *lw as i64 + nx) as usize], want);
                    }
                }
            }
            // A repeating axis keeps only the levels whose node size divides the map.
            if wrap.repeats_u() {
                assert_eq!(p.levels[0].0, w);
                assert!(p.levels.len() as u32 <= w.trailing_zeros() + 1);
            } else {
                assert!(p.levels[0].0 > w);
            }
        }
    }

    /// A clamped 1024² map has 1025 cells a side. Padding them to one top node (2048) would
    /// quadruple the grid; the padding stays within 1/16 of the side and the pyramid keeps
    /// the levels that padding allows (nodes of 64 cells: 1025 → 1088).
    #[test]
    fn clamped_power_of_two_maps_pad_little() {
        let p = CellPyramid::new(&map(1024, 1024, Wrap::Clamp)).expect("fits");
        let (w0, h0, _) = &p.levels[0];
        assert_eq!((*w0, *h0), (1088, 1088));
        assert_eq!(p.levels.len(), 7);
        let (tw, th, _) = p.levels.last().unwrap();
        assert_eq!((*tw, *th), (17, 17), "the top level holds several nodes");
        let built: u64 = p.levels.iter().map(|l| l.2.len() as u64 * 8).sum();
        let grid = Grid::for_map(1024, 1024, Wrap::Clamp).unwrap();
        assert_eq!(
            grid.bytes(),
            built,
            "the size-only estimate is the pyramid's size"
        );
    }

    #[test]
    fn too_wide_clamped_maps_are_refused() {
        let m = HeightMap {
            width: MAX_SIDE,
            height: 1,
            data: vec![0.0; MAX_SIDE as usize],
            wrap: Wrap::Clamp,
        };
        let e = CellPyramid::new(&m).expect_err("16385 cells do not fit");
        assert!(e.contains("16385"), "{e}");
    }
}
