use glam::DVec3;
use tetradisp::render::FrameView;
use tetradisp::shell::{tetra, Shell};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let (px, py): (u32, u32) = (a[1].parse().unwrap(), a[2].parse().unwrap());
    let mut scene = tetradisp::scene::presets::scene(&a[3]).unwrap();
    scene.desc.render.width = 500;
    scene.desc.render.height = 500;
    let mut view = FrameView::from_scene(&scene);
    if a.len() > 6 {
        view.camera.eye = [
            a[4].parse().unwrap(),
            a[5].parse().unwrap(),
            a[6].parse().unwrap(),
        ];
    }
    let shell = Shell::for_scene(&scene, Some(1e-3)).unwrap();
    let hm = scene.heights.as_ref().unwrap();
    let (eye, d) = view.camera.pixel_ray(px, py, 500, 500);
    let mut hits = vec![];
    for (ti, t) in shell.tetrahedra.iter().enumerate() {
        let g = tetra::geometry(&shell.vertices, t).unwrap();
        let (mut zin, mut zout) = (f64::NEG_INFINITY, f64::INFINITY);
        for p in &g.planes {
            let (den, num) = (p.truncate().dot(d), p.w - p.truncate().dot(eye));
            if den < 0.0 {
                zin = zin.max(num / den)
            } else if den > 0.0 {
                zout = zout.min(num / den)
            } else if num < 0.0 {
                zin = f64::INFINITY
            }
        }
        if zin < zout {
            hits.push((zin, zout, ti, g));
        }
    }
    hits.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (zin, zout, ti, g) in hits {
        let tex = |z: f64| (g.tex * (eye + d * z).extend(1.0)).truncate();
        let (ta, tb) = (tex(zin), tex(zout));
        let f = |x: DVec3| x.z - hm.sample(x.x as f32, x.y as f32) as f64;
        let samples: Vec<String> = (0..4)
            .map(|i| format!("{:.5}", f(ta + (tb - ta) * (i as f64 / 3.0))))
            .collect();
        let t = &shell.tetrahedra[ti];
        let cls: Vec<u32> = t.to_vec();
        println!(
            "tet {ti} prism {} z {zin:.5}..{zout:.5} len {:.2e} samples f [{}] verts {:?}",
            ti / 3,
            zout - zin,
            samples.join(", "),
            cls
        );
    }
}
