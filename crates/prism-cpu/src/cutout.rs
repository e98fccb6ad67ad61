//! Alpha cut-outs (glTF `alphaMode: MASK`): what a mesh's BLAS query needs to tell whether a
//! candidate hit lies on an existing part of its triangle.
//!
//! A mesh gets a [`Cutout`] only when some triangle's material has an alpha mask; the
//! others keep the unfiltered BLAS kernels and pay nothing. The test runs during traversal
//! ([`prism_bvh::TriangleBvh8::closest_hit_filtered`]), so closest hits and shadow rays both
//! see through the holes, and a hole never hides what lies behind it.

use crate::texture::alpha_covered;
use crate::world::TriShading;
use prism_core::{Albedo, Material, Texture};
use std::sync::Arc;

/// The materials and textures every cut-out of a world reads.
#[derive(Debug)]
pub struct CutoutMaterials {
    /// Materials by index.
    pub materials: Vec<Material>,
    /// Textures by index.
    pub textures: std::sync::Arc<[Texture]>,
}

/// One mesh's alpha test: its triangles' uvs and materials, and the world's materials.
#[derive(Clone, Debug)]
pub struct Cutout {
    shading: Arc<Vec<TriShading>>,
    materials: Arc<CutoutMaterials>,
}

/// Whether `material` carries an alpha mask.
pub fn has_mask(material: &Material) -> bool {
    matches!(
        material,
        Material::Diffuse {
            albedo: Albedo::Texture { alpha: Some(_), .. }
        } | Material::PartialSpecular {
            albedo: Albedo::Texture { alpha: Some(_), .. },
            ..
        }
    )
}

impl Cutout {
    /// The cut-out of a mesh with shading data `shading`, or `None` when none of its
    /// triangles' materials has an alpha mask. Material indices must be valid (the core
    /// checks references first).
    pub fn of_mesh(
        shading: &Arc<Vec<TriShading>>,
        materials: &Arc<CutoutMaterials>,
    ) -> Option<Self> {
        let masked = |t: &TriShading| has_mask(&materials.materials[t.material as usize]);
        shading.iter().any(masked).then(|| Self {
            shading: Arc::clone(shading),
            materials: Arc::clone(materials),
        })
    }

    /// Whether triangle `prim` (mesh-local) exists at barycentrics `(b1, b2)`: the uv
    /// interpolated as in [`crate::world::World::surface`], then the material's mask.
    #[inline]
    pub fn covered(&self, prim: u32, b1: f32, b2: f32) -> bool {
        let sh = &self.shading[prim as usize];
        let m = &self.materials.materials[sh.material as usize];
        if !has_mask(m) {
            return true;
        }
        let uv = (1.0 - b1 - b2) * sh.uvs[0] + b1 * sh.uvs[1] + b2 * sh.uvs[2];
        alpha_covered(m, uv, &self.materials.textures)
    }
}
