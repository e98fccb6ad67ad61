//! [`TriangleBvh`]: a BVH2 over a triangle mesh, the reference triangle accelerator.
//!
//! The triangles' positions are copied in BVH order, `[[f32; 3]; 3]` (36 bytes) per triangle,
//! apart from anything else: a leaf's triangles are contiguous, and the only other data a query
//! reads is the primitive index array that maps them back to the caller's triangle indices.

use prism_math::{Aabb, Ray, Vec3};

use crate::build::{BuildError, BuildParams};
use crate::bvh::Bvh;
use crate::triangle::{WatertightRay, intersect_triangle};
use crate::validate::ValidateError;

/// The closest hit of a ray with a triangle mesh: what traversal finds. Shading data (normals,
/// uvs, material) is derived afterwards, for the winner only.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Hit {
    /// Ray parameter of the hit, `0 < t < ray.t_max`.
    pub t: f32,
    /// The caller's index of the triangle hit (its position in the input).
    pub prim: u32,
    /// Barycentric weight of the triangle's second vertex.
    pub b1: f32,
    /// Barycentric weight of the third vertex (the first has `1 − b1 − b2`).
    pub b2: f32,
}

const _: () = assert!(size_of::<Hit>() == 16);

/// A triangle as its three vertices.
pub type Triangle = [Vec3; 3];

/// The box of a triangle (empty when a coordinate is not finite: such a triangle is never hit).
pub(crate) fn triangle_bounds(t: &Triangle) -> Aabb {
    let b = Aabb::from_points(t.iter().copied());
    if b.min.is_finite() && b.max.is_finite() {
        b
    } else {
        Aabb::EMPTY
    }
}

/// Gathers an indexed mesh into a triangle soup, checking the indices.
pub fn gather_triangles(
    positions: &[Vec3],
    indices: &[[u32; 3]],
) -> Result<Vec<Triangle>, BuildError> {
    indices
        .iter()
        .enumerate()
        .map(|(t, idx)| {
            let mut tri = [Vec3::ZERO; 3];
            for (v, &i) in tri.iter_mut().zip(idx) {
                *v = *positions
                    .get(i as usize)
                    .ok_or(BuildError::VertexIndexOutOfRange {
                        triangle: t,
                        index: i,
                        vertices: positions.len(),
                    })?;
            }
            Ok(tri)
        })
        .collect()
}

/// Queries every triangle accelerator answers the same way, so tests and benchmarks can treat
/// them alike.
pub trait RayQuery {
    /// The closest hit with `0 < t < ray.t_max`, or `None`. The triangle test is watertight
    /// (Woop et al. 2013); `t` is exactly the distance the triangle kernel computes for that
    /// triangle, so every accelerator agrees with a brute-force loop over
    /// [`intersect_triangle`] (up to which of two triangles at exactly the same `t` is
    /// reported).
    fn closest_hit(&self, ray: &Ray) -> Option<Hit>;
    /// True when some triangle is hit with `0 < t < ray.t_max` (shadow rays); stops at the
    /// first hit found.
    fn any_hit(&self, ray: &Ray) -> bool;
}

/// A BVH2 over triangles, with the positions reordered in BVH order. The reference
/// implementation that the wide [`crate::TriangleBvh8`] is tested against.
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    bvh: Bvh,
    /// `tris[i]` is the caller's triangle `bvh.prim_indices()[i]`.
    tris: Vec<Triangle>,
}

impl TriangleBvh {
    /// The default build: binned SAH, leaves of up to 8 triangles.
    pub fn params() -> BuildParams {
        BuildParams::default()
    }

    /// Builds over a triangle soup; `Hit::prim` is an index into `triangles`.
    pub fn new(triangles: &[Triangle], params: &BuildParams) -> Result<Self, BuildError> {
        let bvh = Bvh::build_triangles(triangles, params)?;
        let tris = bvh
            .prim_indices()
            .iter()
            .map(|&p| triangles[p as usize])
            .collect();
        Ok(Self { bvh, tris })
    }

    /// Builds over an indexed mesh; `Hit::prim` is an index into `indices`.
    pub fn from_indexed(
        positions: &[Vec3],
        indices: &[[u32; 3]],
        params: &BuildParams,
    ) -> Result<Self, BuildError> {
        Self::new(&gather_triangles(positions, indices)?, params)
    }

    /// The underlying BVH (its leaves index [`Self::triangles_in_bvh_order`]).
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The box of all triangles (empty for an empty mesh).
    pub fn bounds(&self) -> Aabb {
        self.bvh.bounds()
    }

    /// The triangles in BVH order: entry `i` is the caller's triangle `bvh().prim_indices()[i]`.
    pub fn triangles_in_bvh_order(&self) -> &[Triangle] {
        &self.tris
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// True for a mesh without triangles.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Bytes of BVH and triangle data (not counting the struct itself).
    pub fn memory_bytes(&self) -> usize {
        size_of_val(self.bvh.nodes())
            + size_of_val(self.bvh.prim_indices())
            + size_of_val(&self.tris[..])
    }

    /// Moves the triangles (same count, same order as at build) and refits the tree: same
    /// topology, new boxes.
    pub fn refit(&mut self, triangles: &[Triangle]) -> Result<(), BuildError> {
        if triangles.len() != self.tris.len() {
            return Err(BuildError::PrimitiveCountChanged {
                expected: self.tris.len(),
                found: triangles.len(),
            });
        }
        for (t, &p) in self.tris.iter_mut().zip(self.bvh.prim_indices()) {
            *t = triangles[p as usize];
        }
        self.bvh
            .refit_with(|p| triangle_bounds(&triangles[p as usize]));
        Ok(())
    }

    /// Checks the tree's invariants ([`ValidateError`]) against `triangles`, the input in the
    /// caller's order: the stored copies must equal it, and the tree must bound it.
    pub fn validate(&self, triangles: &[Triangle]) -> Result<(), ValidateError> {
        if triangles.len() != self.tris.len() {
            return Err(ValidateError::PrimitiveCountMismatch {
                expected: triangles.len(),
                found: self.tris.len(),
            });
        }
        let bounds: Vec<Aabb> = triangles.iter().map(triangle_bounds).collect();
        self.bvh.validate(&bounds)?;
        for (t, &p) in self.tris.iter().zip(self.bvh.prim_indices()) {
            if *t != triangles[p as usize] {
                return Err(ValidateError::TriangleMismatch { prim: p });
            }
        }
        Ok(())
    }
}

impl RayQuery for TriangleBvh {
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        let wray = WatertightRay::new(ray);
        let prims = self.bvh.prim_indices();
        let mut best: Option<Hit> = None;
        self.bvh
            .traverse::<false>(ray, ray.t_max, |first, count, t_max| {
                let mut found = false;
                let range = first as usize..(first + count) as usize;
                for (&[v0, v1, v2], &prim) in self.tris[range.clone()].iter().zip(&prims[range]) {
                    if let Some(h) = intersect_triangle(&wray, *t_max, v0, v1, v2) {
                        *t_max = h.t;
                        best = Some(Hit {
                            t: h.t,
                            prim,
                            b1: h.b1,
                            b2: h.b2,
                        });
                        found = true;
                    }
                }
                found
            });
        best
    }

    fn any_hit(&self, ray: &Ray) -> bool {
        let wray = WatertightRay::new(ray);
        self.bvh
            .traverse::<true>(ray, ray.t_max, |first, count, t_max| {
                self.tris[first as usize..(first + count) as usize]
                    .iter()
                    .any(|&[v0, v1, v2]| intersect_triangle(&wray, *t_max, v0, v1, v2).is_some())
            })
    }
}

/// The closest hit by testing every triangle in order (the oracle of the tests): ties at the
/// same `t` go to the lowest index.
pub fn brute_force_closest(triangles: &[Triangle], ray: &Ray) -> Option<Hit> {
    let wray = WatertightRay::new(ray);
    let mut best: Option<Hit> = None;
    for (i, &[v0, v1, v2]) in triangles.iter().enumerate() {
        let t_max = best.map_or(ray.t_max, |b| b.t);
        if let Some(h) = intersect_triangle(&wray, t_max, v0, v1, v2) {
            best = Some(Hit {
                t: h.t,
                prim: i as u32,
                b1: h.b1,
                b2: h.b2,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hit_is_16_bytes() {
        assert_eq!(size_of::<Hit>(), 16);
    }

    #[test]
    fn a_quad_is_hit_on_both_triangles_and_the_index_maps_back() {
        let p = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let idx = [[0, 1, 2], [0, 2, 3]];
        let bvh = TriangleBvh::from_indexed(&p, &idx, &TriangleBvh::params()).unwrap();
        let down = Vec3::new(0.0, 0.0, -1.0);
        let h = bvh
            .closest_hit(&Ray::new(Vec3::new(0.8, 0.2, 1.0), down))
            .unwrap();
        assert_eq!((h.prim, h.t), (0, 1.0));
        let h = bvh
            .closest_hit(&Ray::new(Vec3::new(0.2, 0.8, 1.0), down))
            .unwrap();
        assert_eq!((h.prim, h.t), (1, 1.0));
        assert!(bvh.any_hit(&Ray::new(Vec3::new(0.2, 0.8, 1.0), down)));
        assert!(!bvh.any_hit(&Ray::segment(Vec3::new(0.2, 0.8, 1.0), down, 0.5)));
        assert!(matches!(
            TriangleBvh::from_indexed(&p, &[[0, 1, 4]], &TriangleBvh::params()),
            Err(BuildError::VertexIndexOutOfRange {
                triangle: 0,
                index: 4,
                vertices: 4
            })
        ));
    }
}
