//! Wavefront OBJ meshes through `tobj`.

use std::path::Path;

use glam::{Vec2, Vec3};

use crate::scene::mesh::Mesh;

#[derive(Debug, thiserror::Error)]
pub enum ObjError {
    #[error("{path}: {message}")]
    Load { path: String, message: String },
    #[error("{path}: no triangles in any object")]
    Empty { path: String },
    #[error("{path}: object {object:?} has {normals} normals for {positions} positions")]
    Mismatch {
        path: String,
        object: String,
        normals: usize,
        positions: usize,
    },
}

/// Loads every object of the file into one mesh. OBJ's `vt` origin is the bottom-left of
/// the image while our v runs down from the first image row, so v = 1 − vt.
pub fn load_obj(path: &Path) -> Result<Mesh, ObjError> {
    let p = path.display().to_string();
    // tobj reads lines as UTF-8 and reports anything else as a bare "read error"; read the
    // file first so that a missing or binary file gets a message that says so.
    let bytes = crate::input::read(path, crate::input::Limit::Obj).map_err(|e| ObjError::Load {
        path: p.clone(),
        message: e,
    })?;
    load_obj_bytes(&bytes, &p)
}

/// [`load_obj`] of bytes already read (`name` for messages): built-in assets.
pub fn load_obj_bytes(bytes: &[u8], name: &str) -> Result<Mesh, ObjError> {
    let p = name.to_string();
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    if std::str::from_utf8(bytes).is_err() || bytes.contains(&0) {
        return Err(ObjError::Load {
            path: p,
            message: "not a text OBJ file (binary data; OBJ is plain text: v, vt, vn, f lines)"
                .into(),
        });
    }
    let (models, _materials) =
        tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &options, |_| {
            // Materials are not used; a missing .mtl is no error.
            Ok(Default::default())
        })
        .map_err(|source| ObjError::Load {
            path: p.clone(),
            message: format!("{source} (in the OBJ text)"),
        })?;
    let mut m = Mesh::default();
    let mut all_have_normals = true;
    let mut all_have_uvs = true;
    for model in &models {
        let mesh = &model.mesh;
        let base = m.positions.len() as u32;
        let count = mesh.positions.len() / 3;
        if !mesh.normals.is_empty() && mesh.normals.len() != mesh.positions.len() {
            return Err(ObjError::Mismatch {
                path: p,
                object: model.name.clone(),
                normals: mesh.normals.len() / 3,
                positions: count,
            });
        }
        all_have_normals &= !mesh.normals.is_empty();
        all_have_uvs &= mesh.texcoords.len() == count * 2;
        for i in 0..count {
            m.positions
                .push(Vec3::from_slice(&mesh.positions[3 * i..3 * i + 3]));
            if let Some(n) = mesh.normals.get(3 * i..3 * i + 3) {
                m.normals.push(Vec3::from_slice(n));
            }
            if let Some(t) = mesh.texcoords.get(2 * i..2 * i + 2) {
                m.uvs.push(Vec2::new(t[0], 1.0 - t[1]));
            }
        }
        for t in mesh.indices.chunks_exact(3) {
            m.triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    if m.triangles.is_empty() {
        return Err(ObjError::Empty { path: p });
    }
    if !all_have_normals {
        m.normals.clear();
    }
    if !all_have_uvs {
        m.uvs.clear();
    }
    Ok(m)
}
