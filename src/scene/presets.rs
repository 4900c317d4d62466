//! Scenes built into the binary: the paper's four test cases and a plain plane. Each is a
//! [`SceneDesc`], so `--dump-scene` prints a TOML file that reproduces it.

use std::path::Path;

use crate::scene::file::{
    DisplacementDesc, MeshDesc, MeshKind, RenderDesc, Scene, SceneDesc, SceneError, ShellDesc,
    Subdivisions, TextureDesc,
};
use crate::scene::heightmap::Wrap;
use crate::scene::{Camera, Light};

pub const PRESETS: &[(&str, &str)] = &[
    ("plane", "flat 2×2 plane, 16×16 quads, no displacement"),
    ("half-donut", "flat plane with a procedural half torus (paper Fig. 6)"),
    ("crater", "flat plane with a real terrain DEM (Jacksboro fault, matplotlib sample data; paper Fig. 9)"),
    ("head", "cylinder with a Cyberware laser head scan (paul, inventor-data; paper Fig. 8)"),
    ("earth", "sphere with ETOPO5 heights ×25 and the Blue Marble texture (paper Figs. 10, 11)"),
    ("torus", "coarse OBJ torus (256 triangles) with thick sine relief: the smooth mapping's test case"),
];

fn camera(eye: [f32; 3], target: [f32; 3], near: f32) -> Camera {
    Camera {
        eye,
        target,
        up: [0.0, 1.0, 0.0],
        fov_y_deg: 45.0,
        near,
        far: 100.0,
    }
}

fn plane_mesh(size: [f32; 2], n: u32) -> MeshDesc {
    MeshDesc {
        kind: MeshKind::Plane,
        size: Some(size.to_vec()),
        subdivisions: Some(Subdivisions::One(n)),
        path: None,
        top: None,
    }
}

fn map(name: &str, scale: f32, wrap: Wrap) -> Option<DisplacementDesc> {
    Some(DisplacementDesc {
        map: Some(format!("@assets/{name}")),
        procedural: None,
        resolution: None,
        param: None,
        scale,
        wrap,
        channel: None,
    })
}

/// The description of a preset.
fn preset_desc(name: &str) -> Option<SceneDesc> {
    let base = |mesh, displacement, camera| SceneDesc {
        mesh,
        displacement,
        camera,
        render: RenderDesc::default(),
        light: Light::default(),
        texture: None,
        shell: ShellDesc::default(),
    };
    Some(match name {
        "plane" => base(
            plane_mesh([2.0, 2.0], 16),
            None,
            camera([1.6, 1.1, 1.9], [0.0, 0.0, 0.0], 0.01),
        ),
        "half-donut" => base(
            plane_mesh([2.0, 2.0], 16),
            // Minor radius 0.15 uv = 0.3 world on a 2-unit plane: scale 0.3 makes the
            // cross-section circular.
            Some(DisplacementDesc {
                map: None,
                procedural: Some("half-donut".into()),
                resolution: Some(256),
                param: None,
                scale: 0.3,
                wrap: Wrap::Clamp,
                channel: None,
            }),
            camera([1.5, 1.4, 1.9], [0.0, 0.05, 0.0], 0.01),
        ),
        // 403×344 texels: the plane keeps the map's aspect. Relief 840 m over ≈30 km is
        // 0.056 on a 2-unit plane; scale 0.12 exaggerates it ×2 (a thinner shell also
        // means fewer tetrahedra along each ray). 16×16 quads: see README (performance).
        "crater" => base(
            plane_mesh([2.0, 2.0 * 344.0 / 403.0], 16),
            map("jacksboro_dem_16bit.png", 0.12, Wrap::Clamp),
            camera([1.3, 1.3, 1.7], [0.0, 0.0, 0.0], 0.01),
        ),
        // The scan's own geometry: base radius = vmin, scale = vmax − vmin reproduce the
        // measured radius r = vmin + D·(vmax − vmin) exactly; y from 0.0588 (v = 0) down.
        "head" => base(
            MeshDesc {
                kind: MeshKind::Cylinder,
                size: Some(vec![0.052_524_1, 0.1616]),
                subdivisions: Some(Subdivisions::Two([32, 12])),
                path: None,
                top: Some(0.0588),
            },
            map(
                "head_cyberware_paul_cyl_16bit.png",
                0.113_086_5 - 0.052_524_1,
                Wrap::RepeatU,
            ),
            camera([0.16, 0.02, 0.38], [0.0, -0.02, 0.0], 0.01),
        ),
        // Relief 15 km on a 6371 km radius is 0.0024; scale 0.06 exaggerates it ×25.
        "earth" => {
            let mut d = base(
                MeshDesc {
                    kind: MeshKind::Sphere,
                    size: Some(vec![1.0]),
                    subdivisions: Some(Subdivisions::Two([32, 16])),
                    path: None,
                    top: None,
                },
                map("earth_etopo5_1024x512_16bit.png", 0.06, Wrap::RepeatU),
                // Looking at Europe (lon 10°E, lat 50°N) as the paper's Fig. 11.
                camera([1.75, 2.05, -0.3], [0.0, 0.0, 0.0], 0.01),
            );
            d.texture = Some(TextureDesc {
                map: "@assets/bluemarble_1024x512.png".into(),
                uv_scale: [1.0, 1.0],
                uv_offset: [0.0, 0.0],
            });
            d
        }
        // Shell thickness 0.12 on a tube of radius 0.35 (34 %), normals 22.5° apart around the
        // ring and 45° around the tube: where the affine mapping's distortion is largest.
        "torus" => base(
            MeshDesc {
                kind: MeshKind::Obj,
                size: None,
                subdivisions: None,
                path: Some("@assets/torus_coarse.obj".into()),
                top: None,
            },
            Some(DisplacementDesc {
                map: None,
                procedural: Some("sine".into()),
                resolution: Some(256),
                param: Some(3.0),
                scale: 0.12,
                wrap: Wrap::Repeat,
                channel: None,
            }),
            camera([1.9, 1.7, 2.3], [0.0, 0.0, 0.0], 0.01),
        ),
        _ => return None,
    })
}

/// The description of preset `name`, or the error that lists where to find the names (the
/// one preset lookup of the project).
pub fn lookup(name: &str) -> Result<SceneDesc, SceneError> {
    preset_desc(name).ok_or_else(|| SceneError::Invalid {
        context: format!("preset {name:?}"),
        message: "unknown; `tetradisp scenes` lists the built-in scenes".into(),
    })
}

/// Preset `name`, built.
pub fn scene(name: &str) -> Result<Scene, SceneError> {
    lookup(name)?.build(name, Path::new("."))
}
