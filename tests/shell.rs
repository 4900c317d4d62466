//! Shells: consistent prism splits (also across welded seams), positive volumes, conforming
//! faces with agreeing affine maps, and conservative tight bounds.

use std::collections::HashMap;

use glam::{Vec2, Vec3};
use proptest::prelude::*;
use tetradisp::scene::heightmap::{HeightMap, Wrap};
use tetradisp::scene::{generators, presets, Mesh};
use tetradisp::shell::{tetra, Shell, ShellOptions};

/// Welded identity of a shell vertex: (welded base id, is top).
fn key(shell: &Shell, mesh: &Mesh, k: u32) -> (u32, bool) {
    let n = shell.base_vertex_count() as u32;
    (mesh.weld[(k % n) as usize], k >= n)
}

/// Checks every property the tetrahedral shell must have; `u_period` is Some(1) where u wraps.
fn check_shell(mesh: &Mesh, shell: &Shell, u_period: Option<f64>) {
    assert_eq!(shell.tetrahedra.len(), 3 * mesh.triangles.len());
    // Positive volume after orientation.
    for t in &shell.tetrahedra {
        assert!(
            tetra::signed_volume(&shell.vertices, t) > 0.0,
            "tetrahedron {t:?} is not positively oriented"
        );
    }
    // The diagonal of every side quad, per welded edge: both prisms must pick the same one.
    let mut diagonal: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
    let mut interior_edges = 0;
    for (p, tri) in mesh.triangles.iter().enumerate() {
        let tets = &shell.tetrahedra[3 * p..3 * p + 3];
        let edges: Vec<((u32, bool), (u32, bool))> = tets
            .iter()
            .flat_map(|t| {
                let k = t.map(|i| key(shell, mesh, i));
                (0..4).flat_map(move |a| (a + 1..4).map(move |b| (k[a], k[b])))
            })
            .collect();
        for e in 0..3 {
            let (a, b) = (
                mesh.weld[tri[e] as usize],
                mesh.weld[tri[(e + 1) % 3] as usize],
            );
            let has = |x: (u32, bool), y: (u32, bool)| {
                edges
                    .iter()
                    .any(|&(p, q)| (p, q) == (x, y) || (q, p) == (x, y))
            };
            let ab = has((a, false), (b, true));
            let ba = has((b, false), (a, true));
            assert!(
                ab ^ ba,
                "side quad {a}-{b} of prism {p} must be split by exactly one diagonal"
            );
            let chosen = if ab { (a, b) } else { (b, a) };
            let edge = (a.min(b), a.max(b));
            if let Some(prev) = diagonal.insert(edge, chosen) {
                interior_edges += 1;
                assert_eq!(
                    prev, chosen,
                    "prisms sharing side {edge:?} split it along different diagonals"
                );
            }
        }
    }
    // Conforming faces: every face is shared by at most two tetrahedra, and exactly the
    // prism-internal faces and the side-quad halves of interior edges are shared.
    type Face = [(u32, bool); 3];
    let mut faces: HashMap<Face, Vec<(usize, [u32; 3])>> = HashMap::new();
    for (ti, t) in shell.tetrahedra.iter().enumerate() {
        for skip in 0..4 {
            let f: Vec<u32> = (0..4).filter(|&i| i != skip).map(|i| t[i]).collect();
            let mut k = [
                key(shell, mesh, f[0]),
                key(shell, mesh, f[1]),
                key(shell, mesh, f[2]),
            ];
            k.sort();
            faces.entry(k).or_default().push((ti, [f[0], f[1], f[2]]));
        }
    }
    let shared: Vec<_> = faces.values().filter(|v| v.len() == 2).collect();
    assert!(
        faces.values().all(|v| v.len() <= 2),
        "a face is shared by more than two tetrahedra"
    );
    assert_eq!(shared.len(), 2 * mesh.triangles.len() + 2 * interior_edges);
    // Welded ids whose duplicates differ in u by other than the period: the poles of a UV
    // sphere, where u is undefined. Their tetrahedra cannot agree in u (an intrinsic
    // singularity of the parametrisation, not a split error), so u is not compared there.
    let mut us: HashMap<u32, Vec<f32>> = HashMap::new();
    for (i, &w) in mesh.weld.iter().enumerate() {
        us.entry(w).or_default().push(mesh.uvs[i].x);
    }
    let singular = |w: u32| {
        let u = &us[&w];
        u.iter().any(|a| {
            u.iter().any(|b| {
                let d = (a - b).abs();
                d > 1e-6 && (d - 1.0).abs() > 1e-6
            })
        })
    };
    // The world→texture maps of two tetrahedra agree on their shared face.
    for pair in shared {
        let (ta, fa) = pair[0];
        let (tb, _) = pair[1];
        let u_defined = fa.iter().all(|&i| !singular(key(shell, mesh, i).0));
        let ma = tetra::world_to_texture(&shell.vertices, &shell.tetrahedra[ta]).unwrap();
        let mb = tetra::world_to_texture(&shell.vertices, &shell.tetrahedra[tb]).unwrap();
        for b in [
            [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
            [0.6, 0.3, 0.1],
            [0.1, 0.1, 0.8],
        ] {
            let x = fa.iter().zip(b).fold(Vec3::ZERO, |acc, (&i, w)| {
                acc + shell.vertices[i as usize].position * w as f32
            });
            let (a, c) = (tetra::apply(&ma, x), tetra::apply(&mb, x));
            let mut du = (a.x - c.x).abs();
            if let Some(p) = u_period {
                du = du.rem_euclid(p).min(p - du.rem_euclid(p));
            }
            // Both maps are inverted in f64 from f32 vertex data; thin shells (1e-3 world)
            // amplify the f32 position error (~1e-7·|x|) by |∂tex/∂x| ≲ 1/thickness ≈ 1e3.
            let tol = 1e-3;
            if !u_defined {
                du = 0.0;
            }
            assert!(
                du < tol && (a.y - c.y).abs() < tol && (a.z - c.z).abs() < tol,
                "maps disagree on a shared face: {a:?} vs {c:?}"
            );
        }
    }
}

fn random_map(seed: u64, w: u32, h: u32, wrap: Wrap) -> HeightMap {
    let mut s = seed | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % 10_000) as f32 / 10_000.0
    };
    let mut m = HeightMap::from_fn(w, h, wrap, |_, _| 0.0);
    for v in &mut m.data {
        *v = next();
    }
    m
}

fn xorshift(seed: u64) -> impl FnMut() -> u64 {
    let mut s = seed | 1;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    }
}

fn shuffled(n: usize, seed: u64) -> Vec<u32> {
    let mut next = xorshift(seed);
    let mut order: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        order.swap(i, (next() % (i as u64 + 1)) as usize);
    }
    order
}

prop_compose! {
    /// A jittered k×k grid with random diagonals, a random vertex enumeration, and one
    /// column of vertices duplicated (same position and uv) for the triangles right of it,
    /// as a uv seam duplicates them. Welded ids come from a second, independent shuffle, so
    /// raw index order and welded order disagree: only ordering by welded id is consistent.
    fn random_mesh()(k in 2u32..6, seed in any::<u64>(), jitter in 0.0f32..0.3)
        (k in Just(k), seed in Just(seed), jitter in Just(jitter),
         diag in proptest::collection::vec(any::<bool>(), (k * k) as usize),
         heights in proptest::collection::vec(-0.2f32..0.2, ((k + 1) * (k + 1)) as usize)) -> Mesh {
        let n = k + 1;
        let seam = k / 2;
        let grid = (n * n) as usize;
        let slot = shuffled(grid + n as usize, seed);
        let weld_of_grid = shuffled(grid, seed.rotate_left(17) ^ 0x9e37_79b9);
        let total = grid + n as usize;
        let mut m = Mesh { positions: vec![Vec3::ZERO; total], uvs: vec![Vec2::ZERO; total], weld: vec![0; total], ..Default::default() };
        for j in 0..n {
            for i in 0..n {
                let g = (j * n + i) as usize;
                let interior = i > 0 && j > 0 && i < k && j < k;
                let off = if interior { jitter * (((g * 7919) % 13) as f32 / 13.0 - 0.5) } else { 0.0 };
                let (u, v) = ((i as f32 + off) / k as f32, (j as f32 - off) / k as f32);
                let p = Vec3::new(u * 2.0 - 1.0, heights[g], v * 2.0 - 1.0);
                let mut copies = vec![slot[g]];
                if i == seam {
                    copies.push(slot[grid + j as usize]);
                }
                for c in copies {
                    m.positions[c as usize] = p;
                    m.uvs[c as usize] = Vec2::new(u, v);
                    m.weld[c as usize] = weld_of_grid[g];
                }
            }
        }
        for j in 0..k {
            for i in 0..k {
                let id = |a: u32, b: u32| {
                    if a == seam && i >= seam { slot[grid + b as usize] } else { slot[(b * n + a) as usize] }
                };
                let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i, j + 1), id(i + 1, j + 1));
                if diag[(j * k + i) as usize] {
                    m.triangles.push([a, c, b]);
                    m.triangles.push([b, c, d]);
                } else {
                    m.triangles.push([a, c, d]);
                    m.triangles.push([a, d, b]);
                }
            }
        }
        m
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn random_meshes_give_conforming_shells(mut mesh in random_mesh(), scale in 0.05f32..0.5, seed in any::<u64>(), loose in any::<bool>()) {
        mesh.validate(true).unwrap();
        let map = random_map(seed, 9, 7, Wrap::Clamp);
        let shell = Shell::build(&mesh, &map, scale, ShellOptions { loose, min_thickness: 0.01, ..Default::default() });
        check_shell(&mesh, &shell, None);
    }
}

#[test]
fn cylinder_and_sphere_seams_split_consistently() {
    for (mut mesh, name) in [
        (generators::cylinder(0.5, 1.0, 0.5, 12, 4), "cylinder"),
        (generators::sphere(1.0, 12, 6), "sphere"),
    ] {
        mesh.validate(true).unwrap();
        let map = random_map(7, 16, 8, Wrap::RepeatU);
        let shell = Shell::build(&mesh, &map, 0.2, ShellOptions::default());
        check_shell(&mesh, &shell, Some(1.0));
        // Seam duplicates are welded: identical shell positions and bounds.
        let n = mesh.vertex_count();
        for a in 0..n {
            for b in 0..n {
                if mesh.weld[a] == mesh.weld[b] {
                    assert_eq!(
                        shell.bounds[a], shell.bounds[b],
                        "{name}: welded {a},{b} got different bounds"
                    );
                    assert_eq!(
                        shell.vertices[n + a].position,
                        shell.vertices[n + b].position
                    );
                }
            }
        }
    }
}

#[test]
fn presets_match_their_own_welding() {
    for name in ["head", "earth"] {
        let scene = presets::scene(name).unwrap();
        let shell = Shell::build(
            &scene.mesh,
            scene.heights.as_ref().unwrap(),
            scene.scale(),
            ShellOptions::default(),
        );
        check_shell(&scene.mesh, &shell, Some(1.0));
    }
}

/// Exhaustive over barycentric grids of every triangle: the bilinear height lies within the
/// interpolated [hmin, hmax]. Tolerance 1e-6: values are ≤ 1 and the interpolation and the
/// bilinear filter each take a handful of f32 roundings (≲ 8 ulp of 1 ≈ 1e-6).
#[test]
fn tight_bounds_are_conservative() {
    for wrap in [Wrap::Clamp, Wrap::RepeatU, Wrap::Repeat] {
        for (w, h) in [(2, 2), (5, 3), (8, 8), (13, 7)] {
            let map = random_map((w * 31 + h) as u64, w, h, wrap);
            let mut meshes = vec![
                generators::plane([2.0, 2.0], 3),
                generators::plane([1.0, 1.0], 1),
            ];
            if wrap.repeats_u() {
                meshes.push(generators::cylinder(0.5, 1.0, 0.5, 5, 2));
            }
            for mut mesh in meshes {
                mesh.validate(true).unwrap();
                let shell = Shell::build(
                    &mesh,
                    &map,
                    0.3,
                    ShellOptions {
                        loose: false,
                        min_thickness: 1e-4,
                        ..Default::default()
                    },
                );
                for t in &mesh.triangles {
                    let steps = 24;
                    for a in 0..=steps {
                        for b in 0..=steps - a {
                            let bary = [
                                a as f32 / steps as f32,
                                b as f32 / steps as f32,
                                (steps - a - b) as f32 / steps as f32,
                            ];
                            let mut uv = Vec2::ZERO;
                            let (mut lo, mut hi) = (0.0, 0.0);
                            for k in 0..3 {
                                let i = t[k] as usize;
                                uv += mesh.uvs[i] * bary[k];
                                lo += shell.bounds[i].0 * bary[k];
                                hi += shell.bounds[i].1 * bary[k];
                            }
                            let d = map.sample(uv.x, uv.y);
                            assert!(
                                lo - 1e-6 <= d && d <= hi + 1e-6,
                                "{w}×{h} {wrap:?}: D({uv}) = {d} outside [{lo}, {hi}]"
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn every_preset_builds_a_shell() {
    for (name, _) in presets::PRESETS {
        let scene = presets::scene(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let Some(map) = &scene.heights else {
            assert_eq!(*name, "plane");
            continue;
        };
        for loose in [false, true] {
            let shell = Shell::build(
                &scene.mesh,
                map,
                scene.scale(),
                ShellOptions {
                    loose,
                    min_thickness: 0.01,
                    ..Default::default()
                },
            );
            assert_eq!(shell.stats.tetrahedra, 3 * scene.mesh.triangles.len());
            assert!(shell.stats.volume > 0.0, "{name}: zero shell volume");
        }
        let tight = Shell::build(&scene.mesh, map, scene.scale(), ShellOptions::default())
            .stats
            .volume;
        let loose = Shell::build(
            &scene.mesh,
            map,
            scene.scale(),
            ShellOptions {
                loose: true,
                min_thickness: 0.01,
                ..Default::default()
            },
        )
        .stats
        .volume;
        assert!(
            tight <= loose * (1.0 + 1e-4),
            "{name}: tight shell {tight} larger than loose {loose}"
        );
    }
}
