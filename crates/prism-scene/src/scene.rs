//! The scene model the render system owns: everything needed to render, independent of the
//! file it came from, and independent of any core's layout.

use prism_core::{
    EmissiveTexture, Environment, Instance, Light, Material, Motion, NormalMap, Shape, Texture,
    View,
};
use prism_math::{Rgb, Vec2, Vec3, Vec4};

/// An indexed triangle mesh in object space.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Name for messages.
    pub name: String,
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, one per position; `None` for flat (face-normal) shading.
    pub normals: Option<Vec<Vec3>>,
    /// Texture coordinates, one per position.
    pub uvs: Option<Vec<Vec2>>,
    /// Tangents for normal maps, one per position (glTF `TANGENT`: unit `xyz` along
    /// increasing `u`, `w = ±1` the bitangent's sign; zero where a vertex has none); `None`
    /// when the file gives none (the core derives them from the uvs).
    pub tangents: Option<Vec<Vec4>>,
    /// Vertex indices, three per triangle, counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
    /// Material index of each triangle (same length as `triangles`).
    pub materials: Vec<u32>,
}

/// A complete scene: what a loader produces and the render system pushes into a core.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The camera.
    pub camera: View,
    /// Materials; shapes and meshes refer to them by index.
    pub materials: Vec<Material>,
    /// The name of each material, same order as `materials`.
    pub material_names: Vec<String>,
    /// Triangle meshes (object space).
    pub meshes: Vec<Mesh>,
    /// Placements of meshes.
    pub instances: Vec<Instance>,
    /// Analytic shapes (world space).
    pub shapes: Vec<Shape>,
    /// Lights.
    pub lights: Vec<Light>,
    /// What escaping rays see.
    pub environment: Environment,
    /// Image textures; textured albedos refer to them by index.
    pub textures: Vec<Texture>,
    /// Emitted radiance of each material, W/(m²·sr) (glTF `emissiveFactor` × strength, OBJ
    /// `Ke`): empty when nothing emits, else one per material. Seen by both integrators; lights
    /// for both (area-sampled by `cook`, point emitters in `whitted`).
    pub emission: Vec<Rgb>,
    /// The emissive texture of each material (glTF `emissiveTexture`, sRGB-decoded), whose
    /// texels multiply its `emission` per hit ([`prism_core::RenderCore::set_emissive_textures`]):
    /// empty when no material has one, else one entry per material.
    pub emissive_textures: Vec<Option<EmissiveTexture>>,
    /// Keyframed motion of the camera, instances and shapes over the shutter
    /// (`camera.shutter_open ..= camera.shutter_close`); empty when nothing moves.
    pub motion: Vec<Motion>,
    /// The normal map of each material (glTF `normalTexture`): empty when no material has
    /// one, else one entry per material.
    pub normal_maps: Vec<Option<NormalMap>>,
    /// glTF `alphaMode: BLEND` coverage of each material (its alpha factor; the texel alpha
    /// of its base colour texture multiplies it, [`prism_core::RenderCore::set_blend`]):
    /// empty when no material blends, else one entry per material, `None` for opaque ones.
    pub blend: Vec<Option<f32>>,
}
