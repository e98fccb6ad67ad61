//! Wavefront OBJ with MTL materials → [`Scene`], through `tobj`.
//!
//! Every OBJ model (`o`/`g` group) becomes one mesh; faces are fan-triangulated (n-gons),
//! negative (relative) indices are resolved, a mesh without normals is flat-shaded. MTL
//! materials map onto Prism's materials by their `illum` model as `docs/materials.md`
//! describes (3 = mirror, 4/6/7/9 = refraction: illum 7 is Whitted glass). A missing or
//! broken `.mtl` is a warning, and its meshes get the default material. Line endings may
//! be CRLF; the last line needs no newline; UTF-16 files (with a byte-order mark) and
//! Latin-1 bytes are accepted (the latter with a warning).

use crate::error::{LoadReport, SceneError};
use crate::image_texture;
use crate::load::read_bytes;
use crate::mesh_scene::{DEFAULT_MATERIAL, MeshMaterials, single_mesh_scene};
use crate::scene::{Mesh, Scene};
use prism_core::{Albedo, Material, Rgb, UvTransform, Wrap};
use prism_math::{Vec2, Vec3};
use std::collections::HashMap;
use std::io::Cursor;
use std::path::Path;

fn invalid(path: &Path, message: String) -> SceneError {
    SceneError::Invalid {
        path: path.to_owned(),
        line: None,
        column: None,
        message,
    }
}

/// OBJ/MTL text as UTF-8: UTF-16 with a byte-order mark is decoded; invalid UTF-8 bytes are
/// replaced (`None` in the second value when that happened nowhere).
fn text(bytes: &[u8]) -> (String, bool) {
    let utf16 = |be: bool| {
        let units: Vec<u16> = bytes[2..]
            .chunks_exact(2)
            .map(|c| {
                if be {
                    u16::from_be_bytes([c[0], c[1]])
                } else {
                    u16::from_le_bytes([c[0], c[1]])
                }
            })
            .collect();
        String::from_utf16_lossy(&units)
    };
    match bytes {
        [0xFE, 0xFF, ..] => (utf16(true), false),
        [0xFF, 0xFE, ..] => (utf16(false), false),
        _ => match String::from_utf8(bytes.to_vec()) {
            Ok(s) => (s.trim_start_matches('\u{feff}').to_owned(), false),
            Err(_) => (String::from_utf8_lossy(bytes).into_owned(), true),
        },
    }
}

/// `[r, g, b]` parsed from a raw MTL value (`Tf 0.5 0.5 0.5`, or one number for all three).
fn rgb_param(s: &str) -> Option<Rgb> {
    let v: Vec<f32> = s
        .split_whitespace()
        .filter_map(|t| t.parse().ok())
        .collect();
    match v.as_slice() {
        [g] => Some(Rgb::splat(*g)),
        [r, g, b, ..] => Some(Rgb::new(*r, *g, *b)),
        _ => None,
    }
}

fn clamp01(c: Rgb) -> Rgb {
    c.map(|v| {
        if v.is_finite() {
            v.clamp(0.0, 1.0)
        } else {
            0.0
        }
    })
}

/// Loads the OBJ file `bytes` read from `path`, with the MTL files it names.
pub fn load_obj(path: &Path, bytes: &[u8]) -> Result<(Scene, LoadReport), SceneError> {
    let mut warnings = Vec::new();
    let (source, lossy) = text(bytes);
    if lossy {
        warnings.push(format!(
            "{}: the file is not UTF-8; invalid bytes were replaced",
            path.display()
        ));
    }
    let dir = path.parent().map(Path::to_owned).unwrap_or_default();
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let mtl_problems = std::cell::RefCell::new(Vec::new());
    let (models, materials) =
        tobj::load_obj_buf(&mut Cursor::new(source.as_bytes()), &options, |p| {
            let file = dir.join(p);
            match read_bytes(&file) {
                Ok(b) => {
                    let (t, _) = text(&b);
                    tobj::load_mtl_buf(&mut Cursor::new(t.as_bytes())).inspect_err(|e| {
                        mtl_problems
                            .borrow_mut()
                            .push(format!("{}: {e}", file.display()));
                    })
                }
                Err(e) => {
                    mtl_problems.borrow_mut().push(e.to_string());
                    Err(tobj::LoadError::OpenFileFailed)
                }
            }
        })
        .map_err(|e| invalid(path, format!("not a readable OBJ file: {e}")))?;
    for p in mtl_problems.into_inner() {
        warnings.push(format!(
            "{}: material library: {p}; its materials are replaced by the default",
            path.display()
        ));
    }
    let materials = materials.unwrap_or_default();

    // Materials: the MTL ones, then the default (for faces without `usemtl` or with an
    // unknown name).
    let mut out = MeshMaterials {
        names: Vec::new(),
        materials: Vec::new(),
        emission: Vec::new(),
        textures: Vec::new(),
    };
    let mut texture_cache: HashMap<String, Option<u32>> = HashMap::new();
    let mut notes: HashMap<&'static str, usize> = HashMap::new();
    for m in &materials {
        let (material, emission) = map_material(
            m,
            &dir,
            &mut out,
            &mut texture_cache,
            &mut warnings,
            &mut notes,
            path,
        );
        out.names.push(m.name.clone());
        out.materials.push(material);
        out.emission.push(emission);
    }
    let default = out.materials.len() as u32;
    out.names.push("default".into());
    out.materials.push(DEFAULT_MATERIAL);
    out.emission.push(Rgb::BLACK);
    if out.emission.iter().all(|e| e.is_black()) {
        out.emission.clear();
    }
    let mut notes: Vec<_> = notes.into_iter().collect();
    notes.sort();
    for (what, n) in notes {
        warnings.push(format!("{}: {what} ({n} materials)", path.display()));
    }

    let mut meshes = Vec::new();
    for model in models {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        let positions: Vec<Vec3> = m
            .positions
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(invalid(
                path,
                format!(
                    "object `{}`: vertex {i} is not a finite point ({})",
                    model.name, positions[i]
                ),
            ));
        }
        let material = match m.material_id {
            Some(id) if id < materials.len() => id as u32,
            _ => default,
        };
        let mut mesh = Mesh {
            name: model.name.clone(),
            positions,
            ..Mesh::default()
        };
        if m.normals.len() == 3 * n && n > 0 {
            mesh.normals = Some(
                m.normals
                    .chunks_exact(3)
                    .map(|c| {
                        Vec3::new(c[0], c[1], c[2])
                            .try_normalize()
                            .unwrap_or(Vec3::ZERO)
                    })
                    .collect(),
            );
        }
        if m.texcoords.len() == 2 * n && n > 0 {
            // OBJ's v runs up the image, Prism's (glTF's) down.
            mesh.uvs = Some(
                m.texcoords
                    .chunks_exact(2)
                    .map(|c| {
                        let uv = Vec2::new(c[0], 1.0 - c[1]);
                        if uv.is_finite() { uv } else { Vec2::ZERO }
                    })
                    .collect(),
            );
        }
        for t in m.indices.chunks_exact(3) {
            if t.iter().any(|&i| i as usize >= n) {
                return Err(invalid(
                    path,
                    format!(
                        "object `{}`: a face refers to a vertex that does not exist",
                        model.name
                    ),
                ));
            }
            mesh.triangles.push([t[0], t[1], t[2]]);
        }
        mesh.materials = vec![material; mesh.triangles.len()];
        meshes.push(mesh);
    }
    Ok(single_mesh_scene(path, meshes, Some(out), warnings))
}

/// One MTL material as a Prism material, with its emission (see `docs/materials.md`).
#[allow(clippy::too_many_arguments)]
fn map_material(
    m: &tobj::Material,
    dir: &Path,
    out: &mut MeshMaterials,
    cache: &mut HashMap<String, Option<u32>>,
    warnings: &mut Vec<String>,
    notes: &mut HashMap<&'static str, usize>,
    path: &Path,
) -> (Material, Rgb) {
    let kd = clamp01(m.diffuse.map_or(Rgb::splat(0.8), Rgb::from));
    let ks = clamp01(m.specular.map_or(Rgb::BLACK, Rgb::from));
    let ke = m
        .emissive
        .map(Rgb::from)
        .or_else(|| m.unknown_param.get("Ke").and_then(|s| rgb_param(s)))
        .unwrap_or(Rgb::BLACK)
        .map(|v| if v.is_finite() { v.max(0.0) } else { 0.0 });
    let ni = m.optical_density.filter(|v| v.is_finite()).unwrap_or(1.5);
    let ior = if ni < 1.0 {
        *notes
            .entry("an index of refraction (Ni) below 1 is raised to 1")
            .or_default() += 1;
        1.0
    } else {
        ni
    };
    let dissolve = m
        .dissolve
        .or_else(|| {
            m.unknown_param
                .get("Tr")
                .and_then(|s| s.trim().parse::<f32>().ok())
                .map(|tr| 1.0 - tr)
        })
        .unwrap_or(1.0);
    let tf = m.unknown_param.get("Tf").and_then(|s| rgb_param(s));
    let mut albedo = Albedo::Constant(kd);
    if let Some(name) = &m.diffuse_texture {
        let t = *cache.entry(name.clone()).or_insert_with(|| {
            let file = dir.join(name.replace('\\', "/"));
            let decoded = read_bytes(&file)
                .map_err(|e| e.to_string())
                .and_then(|b| image_texture::decode(&b, true, Wrap::Repeat, Wrap::Repeat));
            match decoded {
                Ok(t) => {
                    out.textures.push(t);
                    Some((out.textures.len() - 1) as u32)
                }
                Err(e) => {
                    warnings.push(format!(
                        "{}: material `{}`: map_Kd {name}: {e}; the texture is left out",
                        path.display(),
                        m.name
                    ));
                    None
                }
            }
        });
        if let Some(texture) = t {
            albedo = Albedo::Texture {
                texture,
                factor: if m.diffuse.is_some() { kd } else { Rgb::WHITE },
                uv_transform: UvTransform::IDENTITY,
                alpha: None,
            };
        }
    }
    let dielectric = || Material::Dielectric {
        ior,
        absorption: tf.map_or(Rgb::BLACK, |c| clamp01(c).map(|v| -(v.max(1e-6)).ln())),
        roughness: 0.0,
    };
    let mirror_or_partial = |albedo: Albedo| {
        if kd.is_black() {
            Material::Mirror {
                tint: ks,
                roughness: 0.0,
            }
        } else if ks.is_black() {
            Material::Diffuse { albedo }
        } else {
            Material::PartialSpecular {
                albedo,
                specularity: (ks.r + ks.g + ks.b) / 3.0,
                roughness: 0.0,
                metallic_roughness: None,
            }
        }
    };
    let material = match m.illumination_model {
        Some(3) => mirror_or_partial(albedo),
        Some(5 | 8) => Material::Mirror {
            tint: if ks.is_black() { Rgb::WHITE } else { ks },
            roughness: 0.0,
        },
        Some(4 | 6 | 7 | 9) => dielectric(),
        Some(0..=2 | 10) | None => {
            if dissolve < 1.0 {
                *notes
                    .entry("dissolve (d < 1 / Tr > 0) without a refractive illum model is ignored: rendered opaque")
                    .or_default() += 1;
            }
            if !ks.is_black() && m.illumination_model == Some(2) {
                *notes
                    .entry("Phong highlights (Ks, Ns under illum 2) are not part of the Whitted model: diffuse only")
                    .or_default() += 1;
            }
            Material::Diffuse { albedo }
        }
        Some(other) => {
            warnings.push(format!(
                "{}: material `{}`: illum {other} is not one of 0–10; rendered diffuse",
                path.display(),
                m.name
            ));
            Material::Diffuse { albedo }
        }
    };
    (material, ke)
}
