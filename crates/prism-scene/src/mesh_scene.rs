//! Turning bare meshes (OBJ, PLY) into a complete scene: materials, the generated camera,
//! the default light, and the load report that says so.

use crate::error::LoadReport;
use crate::framing;
use crate::scene::{Mesh, Scene};
use prism_core::{Albedo, Environment, Instance, Material, Rgb};
use prism_math::Mat4;
use std::path::Path;

/// The material of meshes whose file gives none: grey Lambert, albedo 0.8.
pub const DEFAULT_MATERIAL: Material = Material::Diffuse {
    albedo: Albedo::Constant(Rgb::new(0.8, 0.8, 0.8)),
};

/// Materials (names, Prism materials, emission, textures) of a mesh file.
pub struct MeshMaterials {
    /// Names, same order.
    pub names: Vec<String>,
    /// The materials.
    pub materials: Vec<Material>,
    /// Emitted radiance per material (empty when nothing emits).
    pub emission: Vec<Rgb>,
    /// Textures the materials refer to.
    pub textures: Vec<prism_core::Texture>,
}

/// A scene of `meshes`, each placed once at the identity, with `materials` (or the default
/// material), the framing camera and the default light.
pub fn single_mesh_scene(
    path: &Path,
    meshes: Vec<Mesh>,
    materials: Option<MeshMaterials>,
    mut warnings: Vec<String>,
) -> (Scene, LoadReport) {
    let m = materials.unwrap_or(MeshMaterials {
        names: vec!["default".into()],
        materials: vec![DEFAULT_MATERIAL],
        emission: Vec::new(),
        textures: Vec::new(),
    });
    let meshes: Vec<Mesh> = meshes
        .into_iter()
        .filter(|m| !m.triangles.is_empty())
        .collect();
    if meshes.is_empty() {
        warnings.push(format!(
            "{}: the file has no triangles: only the background will show",
            path.display()
        ));
    }
    let instances = (0..meshes.len() as u32)
        .map(|mesh| Instance {
            mesh,
            world_from_object: Mat4::IDENTITY,
        })
        .collect();
    let mut scene = Scene {
        camera: framing::framing_camera(None),
        materials: m.materials,
        material_names: m.names,
        meshes,
        instances,
        shapes: Vec::new(),
        lights: Vec::new(),
        environment: Environment::default(),
        textures: m.textures,
        emission: m.emission,
        motion: Vec::new(),
        normal_maps: Vec::new(),
        blend: Vec::new(),
        emissive_textures: Vec::new(),
    };
    scene.camera = framing::framing_camera(framing::scene_bounds(&scene));
    // A scene whose materials emit is lit by them (a Cornell box's ceiling), not by the
    // default light.
    let default_light = scene.emission.is_empty();
    if default_light {
        scene.lights.push(framing::default_light(&scene.camera));
        warnings.push(format!(
            "{}: the format has no camera or lights: the camera frames the bounds and the \
             default light is used",
            path.display()
        ));
    } else {
        warnings.push(format!(
            "{}: the format has no camera or lights: the camera frames the bounds; the scene \
             is lit by its emissive materials (`Ke`; the `whitted` integrator sees each \
             emissive triangle, or group of triangles, as a point emitter at its centre), \
             with no default light",
            path.display()
        ));
    }
    let report = LoadReport {
        warnings,
        camera_generated: true,
        default_light,
        ..LoadReport::default()
    };
    (scene, report)
}
