//! Geometry as it crosses into a core: triangle meshes (Lighthouse's `SetGeometry`),
//! instances of them, and analytic shapes.

use prism_math::{Mat4, Vec3};

/// Per-triangle shading data, the cold half of a mesh (the hot half is the vertex positions).
/// After Lighthouse 2's `CoreTri`: what is needed to shade a hit, not to find it.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct CoreTri {
    /// Shading normals at the three vertices (object space, unit length).
    pub normals: [[f32; 3]; 3],
    /// Texture coordinates at the three vertices.
    pub uvs: [[f32; 2]; 3],
    /// Index into the materials given to [`crate::RenderCore::set_materials`].
    pub material: u32,
    /// Tangents at the three vertices for normal maps (object space; `xyz` the unit
    /// direction of increasing `u`, `w` = ±1 the bitangent's sign, glTF's `TANGENT`): all
    /// zero when the mesh has none, and the core derives the triangle's from its uvs.
    pub tangents: [[f32; 4]; 3],
}

/// One placement of a mesh in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instance {
    /// Index of the mesh, as given to [`crate::RenderCore::set_mesh`].
    pub mesh: u32,
    /// Object space → world space; must be invertible.
    pub world_from_object: Mat4,
}

/// The analytic surfaces a core intersects exactly, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShapeGeometry {
    /// The sphere `|p − center| = radius`, radius > 0; normals point outward.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius, > 0.
        radius: f32,
    },
    /// The infinite plane through `point` with unit `normal` (its front side).
    Plane {
        /// Any point on the plane.
        point: Vec3,
        /// Unit normal of the front side.
        normal: Vec3,
    },
    /// The disk of `radius` around `center` in the plane of unit `normal`.
    Disk {
        /// Centre.
        center: Vec3,
        /// Unit normal of the front side.
        normal: Vec3,
        /// Radius, > 0.
        radius: f32,
    },
    /// The axis-aligned box `[min, max]` (a closed solid: normals point outward).
    Box {
        /// Lower corner.
        min: Vec3,
        /// Upper corner, > `min` on every axis.
        max: Vec3,
    },
}

/// An analytic shape with its material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// The surface.
    pub geometry: ShapeGeometry,
    /// Index into the materials given to [`crate::RenderCore::set_materials`].
    pub material: u32,
}
