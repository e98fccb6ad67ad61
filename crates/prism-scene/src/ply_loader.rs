//! PLY (ASCII, binary little- and big-endian) → a one-mesh [`Scene`], through `ply-rs-bw`.
//!
//! Reads the `vertex` element (`x y z`, optional `nx ny nz` and `u v` / `s t` /
//! `texture_u texture_v`) and the `face` element (`vertex_indices` or `vertex_index`
//! lists, fan-triangulated). Everything else is ignored with a warning. The scene gets the
//! generated camera and default light of [`crate::framing`] and one grey diffuse material.

use crate::error::{LoadReport, SceneError};
use crate::mesh_scene::single_mesh_scene;
use crate::scene::Mesh;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};
use prism_math::{Vec2, Vec3};
use std::path::Path;

fn invalid(path: &Path, message: String) -> SceneError {
    SceneError::Invalid {
        path: path.to_owned(),
        line: None,
        column: None,
        message,
    }
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

fn list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
        _ => return None,
    })
}

/// Loads the PLY file `bytes` read from `path`.
pub fn load_ply(path: &Path, bytes: &[u8]) -> Result<(Scene, LoadReport), SceneError> {
    let parser = Parser::<DefaultElement>::new();
    // The header first: element counts that the file cannot hold are refused before the
    // payload is read (every element takes at least one byte).
    let header = parser
        .read_ply_header(&mut &bytes[..])
        .map_err(|e| invalid(path, format!("not a readable PLY header: {e}")))?;
    for (name, e) in &header.elements {
        if e.count > bytes.len() {
            return Err(invalid(
                path,
                format!(
                    "element `{name}` claims {} items, more than the file's {} bytes can hold",
                    e.count,
                    bytes.len()
                ),
            ));
        }
    }
    let ply = parser
        .read_ply(&mut &bytes[..])
        .map_err(|e| invalid(path, format!("cannot read the PLY data: {e}")))?;
    let mut warnings = Vec::new();
    let empty = Vec::new();
    let vertices = ply.payload.get("vertex").unwrap_or(&empty);
    let faces = ply.payload.get("face").unwrap_or(&empty);
    for name in ply.payload.keys() {
        if name != "vertex" && name != "face" {
            warnings.push(format!(
                "{}: PLY element `{name}` is ignored",
                path.display()
            ));
        }
    }
    let get =
        |v: &DefaultElement, keys: &[&str]| keys.iter().find_map(|k| v.get(*k).and_then(scalar));
    let mut mesh = Mesh {
        name: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        ..Mesh::default()
    };
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    for (i, v) in vertices.iter().enumerate() {
        let (Some(x), Some(y), Some(z)) = (get(v, &["x"]), get(v, &["y"]), get(v, &["z"])) else {
            return Err(invalid(path, format!("vertex {i} lacks x, y or z")));
        };
        let p = Vec3::new(x as f32, y as f32, z as f32);
        if !p.is_finite() {
            return Err(invalid(path, format!("vertex {i} is not finite: {p}")));
        }
        mesh.positions.push(p);
        if let (Some(nx), Some(ny), Some(nz)) = (get(v, &["nx"]), get(v, &["ny"]), get(v, &["nz"]))
        {
            normals.push(
                Vec3::new(nx as f32, ny as f32, nz as f32)
                    .try_normalize()
                    .unwrap_or(Vec3::ZERO),
            );
        }
        if let (Some(u), Some(w)) = (
            get(v, &["u", "s", "texture_u", "texture_s"]),
            get(v, &["v", "t", "texture_v", "texture_t"]),
        ) {
            let uv = Vec2::new(u as f32, w as f32);
            uvs.push(if uv.is_finite() { uv } else { Vec2::ZERO });
        }
    }
    let n = mesh.positions.len();
    if normals.len() == n && n > 0 {
        mesh.normals = Some(normals);
    }
    if uvs.len() == n && n > 0 {
        // PLY's v runs up the image; glTF's (and Prism's textures') down.
        mesh.uvs = Some(uvs.into_iter().map(|t| Vec2::new(t.x, 1.0 - t.y)).collect());
    }
    let mut short = 0usize;
    for (f, face) in faces.iter().enumerate() {
        let Some(idx) = ["vertex_indices", "vertex_index"]
            .iter()
            .find_map(|k| face.get(*k).and_then(list))
        else {
            return Err(invalid(
                path,
                format!("face {f} has no vertex_indices list"),
            ));
        };
        if let Some(bad) = idx.iter().find(|&&i| i < 0 || i as usize >= n) {
            return Err(invalid(
                path,
                format!("face {f} refers to vertex {bad}, but there are {n} vertices"),
            ));
        }
        if idx.len() < 3 {
            short += 1;
            continue;
        }
        for k in 1..idx.len() - 1 {
            mesh.triangles
                .push([idx[0] as u32, idx[k] as u32, idx[k + 1] as u32]);
        }
    }
    if short > 0 {
        warnings.push(format!(
            "{}: {short} faces with fewer than 3 vertices are skipped",
            path.display()
        ));
    }
    mesh.materials = vec![0; mesh.triangles.len()];
    Ok(single_mesh_scene(path, vec![mesh], None, warnings))
}

use crate::scene::Scene;
