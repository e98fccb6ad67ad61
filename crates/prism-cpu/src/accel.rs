//! Ray queries against the whole scene: the closest hit (finding phase of the two-phase
//! intersection) and occlusion. This is the seam the BVH fills; today it is a flat loop over
//! every primitive, which is exact and adequate for scenes of a few dozen primitives.

use crate::shape;
use prism_bvh::{WatertightRay, intersect_triangle};
use prism_core::ShapeGeometry;
use prism_math::{Ray, Vec3};

/// The winner of a closest-hit query: 16 bytes, no shading data (computed later, once).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Primitive id: triangles first (`0..triangle_count`), then analytic shapes.
    pub prim: u32,
    /// Barycentric weight of vertex 1 (triangles only).
    pub b1: f32,
    /// Barycentric weight of vertex 2 (triangles only).
    pub b2: f32,
}

const _: () = assert!(std::mem::size_of::<Hit>() == 16);

/// The world-space primitives, in the layout the queries walk.
#[derive(Clone, Debug, Default)]
pub struct SceneAccel {
    triangles: Vec<[Vec3; 3]>,
    shapes: Vec<ShapeGeometry>,
}

impl SceneAccel {
    /// Builds the structure over world-space triangles and analytic shapes.
    pub fn build(triangles: Vec<[Vec3; 3]>, shapes: Vec<ShapeGeometry>) -> Self {
        Self { triangles, shapes }
    }

    /// Number of triangles (the first primitive id of the shapes).
    pub fn triangle_count(&self) -> u32 {
        self.triangles.len() as u32
    }

    /// The world-space vertices of triangle `prim`.
    pub fn triangle(&self, prim: u32) -> &[Vec3; 3] {
        &self.triangles[prim as usize]
    }

    /// The nearest hit in `(0, ray.t_max)`, if any.
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        let mut t_max = ray.t_max;
        let mut best = None;
        let wray = WatertightRay::new(ray);
        for (i, [v0, v1, v2]) in self.triangles.iter().enumerate() {
            if let Some(h) = intersect_triangle(&wray, t_max, *v0, *v1, *v2) {
                t_max = h.t;
                best = Some(Hit {
                    t: h.t,
                    prim: i as u32,
                    b1: h.b1,
                    b2: h.b2,
                });
            }
        }
        let first_shape = self.triangle_count();
        for (i, s) in self.shapes.iter().enumerate() {
            if let Some(t) = shape::intersect(s, &Ray { t_max, ..*ray }) {
                t_max = t;
                best = Some(Hit {
                    t,
                    prim: first_shape + i as u32,
                    b1: 0.0,
                    b2: 0.0,
                });
            }
        }
        best
    }

    /// True when anything lies on the ray in `(0, ray.t_max)`.
    pub fn any_hit(&self, ray: &Ray) -> bool {
        let wray = WatertightRay::new(ray);
        self.triangles
            .iter()
            .any(|[v0, v1, v2]| intersect_triangle(&wray, ray.t_max, *v0, *v1, *v2).is_some())
            || self
                .shapes
                .iter()
                .any(|s| shape::intersect(s, ray).is_some())
    }
}
