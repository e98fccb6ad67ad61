//! The core's own copy of the scene, flattened for rendering: world-space primitives in the
//! acceleration structure (hot) and their shading data (cold), materials, lights.

use crate::accel::{Hit, SceneAccel};
use crate::shape;
use prism_core::{CoreTri, Environment, Light, Material, Shape};
use prism_math::{Ray, Vec2, Vec3};

/// Per-triangle shading data in world space.
#[derive(Clone, Copy, Debug)]
pub struct TriShading {
    /// Unit shading normals at the vertices.
    pub normals: [Vec3; 3],
    /// Texture coordinates at the vertices.
    pub uvs: [Vec2; 3],
    /// Material index.
    pub material: u32,
}

/// The surface at a hit, computed once for the winning primitive (shading phase).
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    /// Hit point, as accurate as the primitive allows.
    pub p: Vec3,
    /// Unit geometric normal of the primitive's front (outward) side.
    pub ng: Vec3,
    /// Unit shading normal, on the same side as `ng`.
    pub ns: Vec3,
    /// Surface coordinates.
    pub uv: Vec2,
    /// Material index.
    pub material: u32,
}

/// Everything a render reads, in world space.
#[derive(Clone, Debug, Default)]
pub struct World {
    /// The ray-query structure over all primitives.
    pub accel: SceneAccel,
    /// Shading data of each triangle, by primitive id.
    pub tri_shading: Vec<TriShading>,
    /// The analytic shapes (primitive ids after the triangles).
    pub shapes: Vec<Shape>,
    /// Materials by index.
    pub materials: Vec<Material>,
    /// Lights.
    pub lights: Vec<Light>,
    /// What escaping rays see.
    pub environment: Environment,
}

impl World {
    /// Assembles a world; `triangles` and `tri_shading` run in parallel.
    pub fn new(
        triangles: Vec<[Vec3; 3]>,
        tri_shading: Vec<TriShading>,
        shapes: Vec<Shape>,
        materials: Vec<Material>,
        lights: Vec<Light>,
        environment: Environment,
    ) -> Self {
        let geometry = shapes.iter().map(|s| s.geometry).collect();
        Self {
            accel: SceneAccel::build(triangles, geometry),
            tri_shading,
            shapes,
            materials,
            lights,
            environment,
        }
    }

    /// The surface of the hit `hit` of `ray`.
    pub fn surface(&self, ray: &Ray, hit: &Hit) -> SurfaceHit {
        let tri_count = self.accel.triangle_count();
        if hit.prim < tri_count {
            let [v0, v1, v2] = *self.accel.triangle(hit.prim);
            let sh = &self.tri_shading[hit.prim as usize];
            let b0 = 1.0 - hit.b1 - hit.b2;
            // Barycentric interpolation is more accurate than origin + t·dir
            // (Wächter & Binder, RTG ch. 6, section 6.2.2).
            let p = b0 * v0 + hit.b1 * v1 + hit.b2 * v2;
            let ng = (v1 - v0).cross(v2 - v0).normalize_or_zero();
            let ns = (b0 * sh.normals[0] + hit.b1 * sh.normals[1] + hit.b2 * sh.normals[2])
                .try_normalize()
                .unwrap_or(ng);
            let ns = if ns.dot(ng) < 0.0 { -ns } else { ns };
            let uv = b0 * sh.uvs[0] + hit.b1 * sh.uvs[1] + hit.b2 * sh.uvs[2];
            SurfaceHit {
                p,
                ng,
                ns,
                uv,
                material: sh.material,
            }
        } else {
            let s = &self.shapes[(hit.prim - tri_count) as usize];
            let surf = shape::surface(&s.geometry, ray, hit.t);
            SurfaceHit {
                p: surf.p,
                ng: surf.n,
                ns: surf.n,
                uv: surf.uv,
                material: s.material,
            }
        }
    }
}

/// Shading data of a core triangle moved to world space: normals by the inverse transpose
/// `normal_from_object`, renormalised.
pub fn tri_shading_to_world(tri: &CoreTri, normal_from_object: &prism_math::Mat3) -> TriShading {
    TriShading {
        normals: tri
            .normals
            .map(|n| (*normal_from_object * Vec3::from(n)).normalize_or_zero()),
        uvs: tri.uvs.map(Vec2::from),
        material: tri.material,
    }
}
