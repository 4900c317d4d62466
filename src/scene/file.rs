//! Scene files (TOML) and their construction into a [`Scene`]. Presets are the same
//! descriptions built into the binary, so `--dump-scene` prints a file that reproduces them.

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use crate::scene::assets::BUILTIN_ASSETS;
use crate::scene::assets::{load_height_map, load_image, resolve};
use crate::scene::heightmap::{procedural, Channel, HeightMap, Wrap};
use crate::scene::mesh::{Mesh, MeshFixes};
pub use crate::scene::samples::{
    check_adaptive, check_samples, check_secant_steps, Samples, DEFAULT_MAX_SAMPLES,
    DEFAULT_MAX_STEP, DEFAULT_SECANT_STEPS, SAMPLES,
};
use crate::scene::{generators, obj, Camera, Light};

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    pub mesh: MeshDesc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub displacement: Option<DisplacementDesc>,
    pub camera: Camera,
    #[serde(default)]
    pub render: RenderDesc,
    #[serde(default)]
    pub light: Light,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<TextureDesc>,
    #[serde(default)]
    pub shell: ShellDesc,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshKind {
    Plane,
    Cylinder,
    Sphere,
    Obj,
}

/// Subdivision count: one number (n × n for a plane; n around × n/2 along otherwise) or
/// `[around, along]`.
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(untagged)]
pub enum Subdivisions {
    One(u32),
    Two([u32; 2]),
}

impl<'de> Deserialize<'de> for Subdivisions {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            One(i64),
            Two(Vec<i64>),
        }
        let bad = || {
            serde::de::Error::custom(
                "subdivisions must be a positive whole number or [around, along] of two positive whole numbers",
            )
        };
        let count = |n: i64| u32::try_from(n).ok().filter(|&n| n > 0);
        match Raw::deserialize(d).map_err(|_| bad())? {
            Raw::One(n) => count(n).map(Subdivisions::One).ok_or_else(bad),
            Raw::Two(v) => match v[..] {
                [a, b] => match (count(a), count(b)) {
                    (Some(a), Some(b)) => Ok(Subdivisions::Two([a, b])),
                    _ => Err(bad()),
                },
                _ => Err(bad()),
            },
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshDesc {
    pub kind: MeshKind,
    /// plane: [extent x, extent z]; cylinder: [radius, height]; sphere: [radius].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<Vec<f32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub subdivisions: Option<Subdivisions>,
    /// obj: the file (relative to the scene file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// cylinder: y of the v = 0 rim (default: height / 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub top: Option<f32>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisplacementDesc {
    /// PNG height map, relative to the scene file; `@assets/NAME` names a built-in asset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<String>,
    /// half-donut | crater | sine | steps | spikes | sphere-bumps | constant | ramp
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub procedural: Option<String>,
    /// Procedural maps: texels per side (default 256).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resolution: Option<u32>,
    /// Procedural parameter: sine frequency, steps levels, spikes spacing, constant value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub param: Option<f32>,
    /// World units at height 1.0.
    pub scale: f32,
    #[serde(default)]
    pub wrap: Wrap,
    /// Which channel of a colour PNG holds the height.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel: Option<Channel>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderDesc {
    pub width: u32,
    pub height: u32,
    /// Ray samples per fragment: N (the paper's fixed count), "auto", or "exact" (no
    /// samples: the closed-form intersection per texel cell).
    pub samples: Samples,
    /// auto: the longest step between samples, in texels of the height map.
    #[serde(skip_serializing_if = "is_default_max_step")]
    pub max_step: f32,
    /// auto: the most samples a fragment takes.
    #[serde(skip_serializing_if = "is_default_max_samples")]
    pub max_samples: u32,
    /// N and auto: regula falsi steps inside the bracket of the first sign change, one
    /// sample each per hit (0: the paper's single secant step).
    #[serde(skip_serializing_if = "is_default_secant_steps")]
    pub secant_steps: u32,
}

fn is_default_max_step(v: &f32) -> bool {
    *v == DEFAULT_MAX_STEP
}
fn is_default_max_samples(v: &u32) -> bool {
    *v == DEFAULT_MAX_SAMPLES
}
fn is_default_secant_steps(v: &u32) -> bool {
    *v == DEFAULT_SECANT_STEPS
}

impl Default for RenderDesc {
    fn default() -> Self {
        Self {
            width: 500,
            height: 500,
            // Not the paper's N = 4 (`samples = 4` keeps it): its undersampling streaks the
            // ridges of crater and earth. auto with one-texel steps and four secant steps is
            // the cheapest rule measured to keep every preset far within s/256
            // (docs/defaults.md).
            samples: Samples::Auto,
            max_step: DEFAULT_MAX_STEP,
            max_samples: DEFAULT_MAX_SAMPLES,
            secant_steps: DEFAULT_SECANT_STEPS,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureDesc {
    /// Colour PNG/JPEG, relative to the scene file or `@assets/NAME`.
    pub map: String,
    /// Its own uv set: uv_texture = uv · uv_scale + uv_offset.
    #[serde(default = "one2", deserialize_with = "crate::scene::fixed::finite")]
    pub uv_scale: [f32; 2],
    #[serde(default, deserialize_with = "crate::scene::fixed::finite")]
    pub uv_offset: [f32; 2],
}

fn one2() -> [f32; 2] {
    [1.0, 1.0]
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShellDesc {
    /// The paper's [0, 1] shell instead of tight per-vertex bounds.
    pub loose: bool,
    /// Smallest hmax − hmin at a vertex, in height units (keeps tetrahedra non-degenerate).
    pub min_thickness: f32,
    /// "affine" (the paper: affine per tetrahedron) or "smooth" (through each prism's
    /// smooth shell, interpolated and normalised normals).
    #[serde(skip_serializing_if = "is_affine")]
    pub mapping: crate::shell::Mapping,
    /// Split base triangles whose tetrahedral distortion exceeds this many s (see
    /// `shell::refine`); the alternative to the smooth mapping.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine_to: Option<f32>,
}

fn is_affine(m: &crate::shell::Mapping) -> bool {
    *m == crate::shell::Mapping::Affine
}

impl Default for ShellDesc {
    fn default() -> Self {
        Self {
            loose: false,
            min_thickness: 0.01,
            mapping: crate::shell::Mapping::Affine,
            refine_to: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{context}: {message}")]
    Invalid { context: String, message: String },
    #[error("{0}")]
    Io(String),
}

/// Most base triangles a scene may have (see the error message for why).
pub const MAX_TRIANGLES: usize = 1 << 20;

/// A scene ready to render.
#[derive(Clone)]
pub struct Scene {
    pub name: String,
    pub desc: SceneDesc,
    pub mesh: Mesh,
    pub mesh_fixes: MeshFixes,
    pub heights: Option<HeightMap>,
    pub texture: Option<image::RgbaImage>,
    /// What `[shell] refine_to` did to the base mesh.
    pub refinement: Option<crate::shell::refine::RefineStats>,
}

impl Scene {
    pub fn camera(&self) -> Camera {
        self.desc.camera
    }
    pub fn scale(&self) -> f32 {
        self.desc.displacement.as_ref().map_or(0.0, |d| d.scale)
    }

    /// Splits the base triangles whose tetrahedral distortion exceeds `tolerance`·s
    /// (`shell::refine`) and records it in `desc.shell.refine_to` and `refinement`.
    /// Without displacement there is nothing to refine.
    pub fn refine(&mut self, tolerance: f32) -> Result<(), String> {
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(format!(
                "{tolerance} must be a positive number (a distortion in units of s)"
            ));
        }
        let Some(heights) = &self.heights else {
            return Ok(());
        };
        if self.scale() == 0.0 {
            return Ok(()); // a flat shell has no distortion to refine
        }
        // The distortion is a distance in the shell's f32 geometry, in units of s: below a
        // few ulps of the mesh's extent it is rounding, which no split removes, and the
        // refinement would only run all its rounds to the triangle limit before giving up.
        let extent = crate::shell::mesh_extent(&self.mesh) as f64;
        let resolvable = 4.0 * f32::EPSILON as f64 * extent / (self.scale().abs() as f64);
        if (tolerance as f64) < resolvable {
            return Err(format!(
                "{tolerance} is below what f32 geometry resolves for this mesh and scale \
                 ({resolvable:.1e}: 4 ulps of the mesh's extent {extent:.3} over s = {})",
                self.scale()
            ));
        }
        let sh = &self.desc.shell;
        let (mesh, stats) = crate::shell::refine::refine(
            &self.mesh,
            heights,
            self.scale(),
            crate::shell::ShellOptions {
                loose: sh.loose,
                min_thickness: sh.min_thickness,
                mapping: crate::shell::Mapping::Affine,
            },
            tolerance,
            MAX_TRIANGLES,
        );
        self.mesh = mesh;
        self.desc.shell.refine_to = Some(tolerance);
        self.refinement = Some(stats);
        Ok(())
    }
}

impl SceneDesc {
    pub fn from_toml(text: &str, path: &str) -> Result<Self, SceneError> {
        // toml's messages name the line, column and key ("unknown field `x`").
        toml::from_str(text).map_err(|e| SceneError::Parse {
            path: path.to_string(),
            message: e.to_string(),
        })
    }

    /// The same scene re-meshed with `n` subdivisions: the one rule for sweeps (a plane gets
    /// n × n quads; a cylinder or sphere n around and the scene file's rule along).
    pub fn with_subdivisions(&self, n: u32) -> Self {
        let mut d = self.clone();
        d.mesh.subdivisions = Some(Subdivisions::One(n));
        d
    }

    /// TOML text of this description; floats are printed at f32 precision (1.3, not
    /// 1.2999999523162842) since that is what the scene holds.
    pub fn to_toml(&self) -> String {
        fn shorten(v: &mut toml::Value) {
            match v {
                toml::Value::Float(f) => *f = format!("{}", *f as f32).parse().unwrap_or(*f),
                toml::Value::Array(a) => a.iter_mut().for_each(shorten),
                toml::Value::Table(t) => t.iter_mut().for_each(|(_, v)| shorten(v)),
                _ => {}
            }
        }
        let mut v = toml::Value::try_from(self).expect("scene descriptions serialise");
        shorten(&mut v);
        toml::to_string(&v).expect("scene descriptions serialise")
    }

    /// Builds meshes and maps; `base` resolves relative paths (the scene file's folder).
    pub fn build(&self, name: &str, base: &Path) -> Result<Scene, SceneError> {
        self.build_from(name, name, base)
    }

    /// [`Self::build`], with errors naming `origin` (the scene file's path) instead of the
    /// scene's name.
    pub fn build_from(&self, name: &str, origin: &str, base: &Path) -> Result<Scene, SceneError> {
        let invalid = |context: &str, message: String| SceneError::Invalid {
            context: format!("{origin}: {context}"),
            message,
        };
        self.camera.validate().map_err(|m| invalid("[camera]", m))?;
        let r = &self.render;
        if r.width == 0 || r.height == 0 || r.width > 16384 || r.height > 16384 {
            return Err(invalid(
                "[render] width/height",
                format!("{}×{} must be within 1..=16384", r.width, r.height),
            ));
        }
        if let Samples::Fixed(n) = r.samples {
            check_samples(n).map_err(|m| invalid("[render] samples", m))?;
        }
        check_adaptive(r.max_step, r.max_samples).map_err(|m| invalid("[render]", m))?;
        check_secant_steps(r.secant_steps).map_err(|m| invalid("[render]", m))?;
        if !(self.shell.min_thickness > 0.0 && self.shell.min_thickness <= 1.0) {
            return Err(invalid(
                "[shell] min_thickness",
                format!("{} must lie in (0, 1]", self.shell.min_thickness),
            ));
        }
        let mut mesh = self.build_mesh(base).map_err(|m| invalid("[mesh]", m))?;
        let heights = match &self.displacement {
            None => None,
            Some(d) => {
                if !d.scale.is_finite() {
                    return Err(invalid(
                        "[displacement] scale",
                        format!("{} is not finite", d.scale),
                    ));
                }
                Some(d.build(base).map_err(|m| invalid("[displacement]", m))?)
            }
        };
        let fixes = mesh
            .validate(heights.is_some())
            .map_err(|e| invalid("[mesh]", e.to_string()))?;
        let extent = crate::shell::mesh_extent(&mesh);
        let reach = mesh
            .positions
            .iter()
            .map(|p| p.abs().max_element())
            .fold(0.0f32, f32::max);
        // f32 positions resolve reach·2^-24; a mesh spanning fewer than ~500 of those steps
        // (2^-15 of its distance from the origin) is quantised into visible facets.
        if extent < reach * (1.0 / 32768.0) {
            return Err(invalid(
                "[mesh]",
                format!(
                    "the mesh spans {extent:.3e} but lies {reach:.3e} from the origin, where f32 coordinates resolve only {:.1e}: move it towards the origin",
                    reach * f32::EPSILON
                ),
            ));
        }
        if mesh.triangles.len() > MAX_TRIANGLES {
            return Err(invalid(
                "[mesh]",
                format!(
                    "{} triangles exceed the limit of {MAX_TRIANGLES}: each becomes a prism of three tetrahedra, and every frame stages ~1.1 kB per triangle ({:.1} GB here)",
                    mesh.triangles.len(),
                    mesh.triangles.len() as f64 * 1.1e3 / 1e9
                ),
            ));
        }
        if extent > crate::shell::MAX_MESH_EXTENT {
            return Err(invalid(
                "[mesh]",
                format!(
                    "the mesh spans {extent:.3e}, more than {:.0e}: the near-plane table's face planes grow like the cube of the shell's size and would overflow f32; scale the mesh down",
                    crate::shell::MAX_MESH_EXTENT
                ),
            ));
        }
        if let Some(d) = &self.displacement {
            // A non-zero scale below the f32 floor would be built at the floor instead
            // (`shell::geometric_scale`): a surface taller than asked by up to 2^-14 of the
            // mesh's size, which a close view shows (a 1e5-wide plane: 8.6 units, over a
            // camera 2 units above it). Said here instead of rendered silently.
            let floor = crate::shell::MIN_SCALE_FRACTION * extent;
            if d.scale != 0.0 && d.scale.abs() < floor {
                return Err(invalid(
                    "[displacement] scale",
                    format!(
                        "{} is below the f32 floor of 2^-14 × the mesh's size ({floor:.3e} for a mesh spanning {extent:.3e}): the shell's faces would lie closer than f32 coordinates of that size separate; raise the scale to at least {floor:.3e}, or scale the mesh down",
                        d.scale
                    ),
                ));
            }
            let limit = crate::shell::MAX_SCALE_FACTOR * crate::shell::mesh_extent(&mesh);
            if d.scale.abs() > limit {
                return Err(invalid(
                    "[displacement] scale",
                    format!(
                        "{} exceeds the limit of {} × the mesh's size ({limit:.3e}): the shell's f32 geometry loses its precision beyond",
                        d.scale,
                        crate::shell::MAX_SCALE_FACTOR
                    ),
                ));
            }
        }
        self.light.validate().map_err(|m| invalid("[light]", m))?;
        if let Some(t) = &self.texture {
            if !t.uv_scale.iter().chain(&t.uv_offset).all(|v| v.is_finite()) {
                return Err(invalid(
                    "[texture]",
                    format!(
                        "uv_scale {:?} and uv_offset {:?} must be finite",
                        t.uv_scale, t.uv_offset
                    ),
                ));
            }
        }
        let texture = match &self.texture {
            None => None,
            Some(t) => Some(
                load_image(&t.map, base)
                    .map_err(|m| invalid("[texture] map", m))?
                    .to_rgba8(),
            ),
        };
        Ok(Scene {
            name: name.to_string(),
            desc: self.clone(),
            mesh,
            mesh_fixes: fixes,
            heights,
            texture,
            refinement: None,
        })
        .and_then(|mut scene| match self.shell.refine_to {
            Some(e) => {
                scene
                    .refine(e)
                    .map_err(|m| invalid("[shell] refine_to", m))?;
                Ok(scene)
            }
            None => Ok(scene),
        })
    }

    fn build_mesh(&self, base: &Path) -> Result<Mesh, String> {
        let m = &self.mesh;
        let size = |n: usize, default: &[f32]| -> Result<Vec<f32>, String> {
            let s = m.size.clone().unwrap_or_else(|| default.to_vec());
            if s.len() != n || s.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(format!("size = {s:?}: need {n} positive number(s)"));
            }
            Ok(s)
        };
        let subdiv = |default: [u32; 2]| -> Result<[u32; 2], String> {
            let s = match m.subdivisions {
                None => default,
                Some(Subdivisions::One(0)) => {
                    return Err("subdivisions = 0 must be positive".into());
                }
                Some(Subdivisions::One(n)) => [n, (n / 2).max(1)],
                Some(Subdivisions::Two(s)) => s,
            };
            if s[0] == 0 || s[1] == 0 {
                return Err(format!(
                    "subdivisions = {s:?}: both counts must be positive"
                ));
            }
            if s[0] as u64 * s[1] as u64 > (MAX_TRIANGLES / 2) as u64 {
                return Err(format!(
                    "subdivisions = {s:?} give {} cells; at most {} (2 triangles each) are allowed",
                    s[0] as u64 * s[1] as u64,
                    MAX_TRIANGLES / 2
                ));
            }
            Ok(s)
        };
        Ok(match m.kind {
            MeshKind::Plane => {
                let s = size(2, &[2.0, 2.0])?;
                let n = match m.subdivisions {
                    Some(Subdivisions::Two(_)) => {
                        return Err("plane subdivisions is one number (n × n quads)".into())
                    }
                    _ => subdiv([16, 16])?[0],
                };
                generators::plane([s[0], s[1]], n)
            }
            MeshKind::Cylinder => {
                let s = size(2, &[0.5, 1.0])?;
                let [around, along] = subdiv([32, 8])?;
                generators::cylinder(s[0], s[1], m.top.unwrap_or(s[1] / 2.0), around, along)
            }
            MeshKind::Sphere => {
                let s = size(1, &[1.0])?;
                let [around, along] = subdiv([32, 16])?;
                generators::sphere(s[0], around, along)
            }
            MeshKind::Obj => {
                let p = m
                    .path
                    .as_ref()
                    .ok_or("kind = \"obj\" needs path = \"FILE.obj\"")?;
                match resolve(p, base)? {
                    Ok(bytes) => obj::load_obj_bytes(bytes, p).map_err(|e| e.to_string())?,
                    Err(path) => obj::load_obj(&path).map_err(|e| e.to_string())?,
                }
            }
        })
    }
}

impl DisplacementDesc {
    fn build(&self, base: &Path) -> Result<HeightMap, String> {
        let mut map = match (&self.map, &self.procedural) {
            (Some(_), Some(_)) => return Err("give either map or procedural, not both".into()),
            (None, None) => return Err("needs map = \"FILE.png\" or procedural = \"NAME\"".into()),
            (Some(m), None) => load_height_map(m, base, self.channel)?,
            (None, Some(p)) => {
                let n = self.resolution.unwrap_or(256);
                if !(2..=8192).contains(&n) {
                    return Err(format!("resolution = {n} must be within 2..=8192"));
                }
                let param = self.param;
                if let Some(x) = param.filter(|x| !x.is_finite()) {
                    return Err(format!("param = {x} must be a finite number"));
                }
                match p.as_str() {
                    "half-donut" => procedural::half_donut(n),
                    "crater" => procedural::crater(n),
                    "sine" => procedural::sine(n, param.unwrap_or(4.0)),
                    "steps" => procedural::steps(n, param.unwrap_or(4.0) as u32),
                    "spikes" => procedural::spikes(n, param.unwrap_or(16.0) as u32),
                    "constant" => procedural::constant(n, param.unwrap_or(0.5)),
                    "sphere-bumps" => procedural::sphere_bumps(n, param.unwrap_or(6.0)),
                    "ramp" => procedural::ramp(n),
                    other => {
                        return Err(format!(
                            "procedural = {other:?} is not one of half-donut, crater, sine, steps, spikes, sphere-bumps, constant, ramp"
                        ))
                    }
                }
            }
        };
        map.wrap = self.wrap;
        Ok(map)
    }
}

/// Reads and builds a scene file.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let bytes = crate::input::read(path, crate::input::Limit::Scene)
        .map_err(|e| SceneError::Io(format!("{}: {e}", path.display())))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| SceneError::Io(format!("{}: not UTF-8 text", path.display())))?;
    let desc = SceneDesc::from_toml(&text, &path.display().to_string())?;
    let base = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
    desc.build_from(&name, &path.display().to_string(), base)
}
