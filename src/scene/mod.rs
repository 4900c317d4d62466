//! Scene input: meshes, generators, OBJ, height maps, textures, cameras and scene files.

pub mod assets;
pub mod camera;
pub mod camera_path;
pub mod cell_pyramid;
pub mod file;
pub mod fixed;
pub mod generators;
pub mod heightmap;
pub mod map_memory;
pub mod mesh;
pub mod obj;
pub mod presets;
pub mod samples;
pub mod walkable;

pub use camera::{Camera, Light};
pub use file::{load_scene, Samples, Scene, SceneDesc};
pub use heightmap::HeightMap;
pub use mesh::Mesh;
