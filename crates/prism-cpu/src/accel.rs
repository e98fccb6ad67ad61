//! Ray queries against the whole scene: the closest hit (finding phase of the two-phase
//! intersection) and occlusion, through a two-level BVH.
//!
//! - Bottom level (BLAS): one [`TriangleBvh8`] per mesh, over its object-space triangles,
//!   built once when the mesh arrives ([`MeshAccel`]); every instance of the mesh shares it.
//! - Top level (TLAS): a binned-SAH [`Bvh`] over the world bounds of the instances and of the
//!   bounded analytic shapes, rebuilt (cheaply) when instances or shapes change; an instance
//!   transform can change without touching its mesh's BVH. Unbounded shapes (infinite planes)
//!   are tested after the TLAS, in a short linear list.
//!
//! Meshes with alpha-masked materials (glTF `MASK`) carry a [`Cutout`] and take the BLAS's
//! filtered queries, which reject candidates in the holes during traversal; solid meshes take
//! the unfiltered kernels.
//!
//! Instances whose transform is the identity are queried with the world ray itself, so meshes
//! given in world space are intersected exactly as a flat loop would (same `t`, bit for bit).
//! Other instances get the ray in object space (`M⁻¹·o`, `M⁻¹·d`, the direction not
//! renormalised, so `t` is the same parameter in both spaces).

use crate::cutout::Cutout;
use crate::shape;
use prism_bvh::{BuildError, BuildParams, Bvh, RayQuery, Tally, TriangleBvh8};
use prism_core::ShapeGeometry;
use prism_math::{Aabb, Mat4, Ray, Vec3};
use std::sync::Arc;

/// The winner of a closest-hit query: 16 bytes, no shading data (computed later, once).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Primitive id: the triangles of every instance first (instance by instance, see
    /// [`SceneAccel::locate_triangle`]), then the analytic shapes.
    pub prim: u32,
    /// Barycentric weight of vertex 1 (triangles only).
    pub b1: f32,
    /// Barycentric weight of vertex 2 (triangles only).
    pub b2: f32,
}

const _: () = assert!(std::mem::size_of::<Hit>() == 16);

/// A mesh's bottom-level structure and its object-space triangles (for the shading phase).
#[derive(Debug)]
pub struct MeshAccel {
    /// Object-space triangles, in the mesh's order.
    pub triangles: Vec<[Vec3; 3]>,
    bvh: TriangleBvh8,
}

impl MeshAccel {
    /// Builds the BVH over `triangles` (object space).
    pub fn build(triangles: Vec<[Vec3; 3]>) -> Result<Self, BuildError> {
        let bvh = TriangleBvh8::new(&triangles, &TriangleBvh8::params())?;
        Ok(Self { triangles, bvh })
    }

    /// Object-space bounds.
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(self.triangles.iter().flatten().copied())
    }
}

/// One placement of a mesh.
#[derive(Clone, Debug)]
struct PlacedMesh {
    mesh: Arc<MeshAccel>,
    /// `None` for the identity.
    object_from_world: Option<Mat4>,
    /// Primitive id of the instance's first triangle.
    first_prim: u32,
    /// The alpha test of a mesh with cut-outs; `None`: every triangle is solid, the BLAS
    /// queries run unfiltered.
    cutout: Option<Cutout>,
}

impl PlacedMesh {
    /// The BLAS's closest hit of `local` (object space), through the cut-outs.
    #[inline]
    fn closest(&self, local: &Ray) -> Option<prism_bvh::Hit> {
        match &self.cutout {
            None => self.mesh.bvh.closest_hit(local),
            Some(c) => self
                .mesh
                .bvh
                .closest_hit_filtered(local, |p, b1, b2| c.covered(p, b1, b2)),
        }
    }

    /// Whether the BLAS occludes `local`, through the cut-outs.
    #[inline]
    fn occluded(&self, local: &Ray) -> bool {
        match &self.cutout {
            None => self.mesh.bvh.any_hit(local),
            Some(c) => self
                .mesh
                .bvh
                .any_hit_filtered(local, |p, b1, b2| c.covered(p, b1, b2)),
        }
    }

    /// [`PlacedMesh::closest`] reporting its work to `tally`.
    fn closest_tallied<T: Tally>(&self, local: &Ray, tally: &mut T) -> Option<prism_bvh::Hit> {
        match &self.cutout {
            None => self.mesh.bvh.closest_hit_tallied(local, tally),
            Some(c) => self
                .mesh
                .bvh
                .closest_hit_filtered_tallied(local, tally, |p, b1, b2| c.covered(p, b1, b2)),
        }
    }
}

/// The world's primitives, in the layout the queries walk.
#[derive(Clone, Debug, Default)]
pub struct SceneAccel {
    instances: Vec<PlacedMesh>,
    /// `first_prim` of every instance, ascending (for [`SceneAccel::locate_triangle`]).
    instance_starts: Vec<u32>,
    shapes: Vec<ShapeGeometry>,
    /// TLAS items: `0..instances.len()` are instances, then `bounded_shapes` entries.
    tlas: Option<Bvh>,
    bounded_shapes: Vec<u32>,
    unbounded_shapes: Vec<u32>,
    triangle_count: u32,
}

/// World bounds of an analytic shape, or `None` when it is unbounded.
fn shape_bounds(s: &ShapeGeometry) -> Option<Aabb> {
    match *s {
        ShapeGeometry::Sphere { center, radius } => Some(Aabb::new(
            center - Vec3::splat(radius),
            center + Vec3::splat(radius),
        )),
        ShapeGeometry::Disk {
            center,
            normal,
            radius,
        } => {
            // Extent of a disk along axis i: radius · sqrt(1 − n_i²).
            let e = radius * (Vec3::ONE - normal * normal).max(Vec3::ZERO).sqrt();
            Some(Aabb::new(center - e, center + e))
        }
        ShapeGeometry::Box { min, max } => Some(Aabb::new(min, max)),
        ShapeGeometry::Plane { .. } => None,
    }
}

/// World bounds of object-space box `b` under `m` (its eight corners transformed).
fn transform_bounds(b: &Aabb, m: &Mat4) -> Aabb {
    Aabb::from_points((0..8).map(|i| {
        let corner = Vec3::new(
            if i & 1 == 0 { b.min.x } else { b.max.x },
            if i & 2 == 0 { b.min.y } else { b.max.y },
            if i & 4 == 0 { b.min.z } else { b.max.z },
        );
        m.transform_point3(corner)
    }))
}

impl SceneAccel {
    /// Builds the top level over placed meshes (each with its transform) and analytic
    /// shapes. The meshes' own BVHs are shared, not rebuilt.
    pub fn build(
        instances: &[(Arc<MeshAccel>, Mat4)],
        shapes: Vec<ShapeGeometry>,
    ) -> Result<Self, BuildError> {
        let mut placed = Vec::with_capacity(instances.len());
        let mut items = Vec::with_capacity(instances.len() + shapes.len());
        let mut first_prim = 0u32;
        for (mesh, world_from_object) in instances {
            let identity = *world_from_object == Mat4::IDENTITY;
            items.push(if identity {
                mesh.bounds()
            } else {
                transform_bounds(&mesh.bounds(), world_from_object)
            });
            placed.push(PlacedMesh {
                mesh: Arc::clone(mesh),
                object_from_world: (!identity).then(|| world_from_object.inverse()),
                first_prim,
                cutout: None,
            });
            let n = u32::try_from(mesh.triangles.len()).ok();
            first_prim =
                n.and_then(|n| first_prim.checked_add(n))
                    .ok_or(BuildError::InvalidParams(
                        "more than 2³² triangles in the scene",
                    ))?;
        }
        let (mut bounded_shapes, mut unbounded_shapes) = (Vec::new(), Vec::new());
        for (i, s) in shapes.iter().enumerate() {
            match shape_bounds(s) {
                Some(b) => {
                    items.push(b);
                    bounded_shapes.push(i as u32);
                }
                None => unbounded_shapes.push(i as u32),
            }
        }
        let tlas = if items.is_empty() {
            None
        } else {
            let params = BuildParams {
                max_leaf_size: 1,
                ..BuildParams::default()
            };
            Some(Bvh::build(&items, &params)?)
        };
        Ok(Self {
            instance_starts: placed.iter().map(|p| p.first_prim).collect(),
            instances: placed,
            shapes,
            tlas,
            bounded_shapes,
            unbounded_shapes,
            triangle_count: first_prim,
        })
    }

    /// Gives instance `instance` the alpha test `cutout` (`None`: solid, the default).
    pub fn set_cutout(&mut self, instance: usize, cutout: Option<Cutout>) {
        self.instances[instance].cutout = cutout;
    }

    /// Number of triangles over all instances (the first primitive id of the shapes).
    pub fn triangle_count(&self) -> u32 {
        self.triangle_count
    }

    /// The instance and the mesh-local triangle index of triangle primitive `prim`.
    pub fn locate_triangle(&self, prim: u32) -> (usize, u32) {
        let instance = self.instance_starts.partition_point(|&s| s <= prim) - 1;
        (instance, prim - self.instances[instance].first_prim)
    }

    /// The mesh of instance `instance`.
    pub fn instance_mesh(&self, instance: usize) -> &MeshAccel {
        &self.instances[instance].mesh
    }

    /// `ray` in the object space of instance `instance` (unchanged for identity instances).
    #[inline]
    fn to_object(&self, instance: usize, ray: &Ray) -> Ray {
        match &self.instances[instance].object_from_world {
            None => *ray,
            Some(m) => Ray::segment(
                m.transform_point3(ray.origin),
                m.transform_vector3(ray.dir),
                ray.t_max,
            ),
        }
    }

    /// The nearest hit in `(0, ray.t_max)`, if any.
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        if let Some(tlas) = &self.tlas {
            let n_inst = self.instances.len() as u32;
            tlas.closest_hit(ray, |item, r| {
                if item < n_inst {
                    let local = self.to_object(item as usize, r);
                    let h = self.instances[item as usize].closest(&local)?;
                    let prim = self.instances[item as usize].first_prim + h.prim;
                    best = Some(Hit {
                        t: h.t,
                        prim,
                        b1: h.b1,
                        b2: h.b2,
                    });
                    Some(h.t)
                } else {
                    let s = self.bounded_shapes[(item - n_inst) as usize];
                    let t = shape::intersect(&self.shapes[s as usize], r)?;
                    best = Some(Hit {
                        t,
                        prim: self.triangle_count + s,
                        b1: 0.0,
                        b2: 0.0,
                    });
                    Some(t)
                }
            });
            if let Some(h) = &best {
                t_max = h.t;
            }
        }
        for &s in &self.unbounded_shapes {
            if let Some(t) = shape::intersect(&self.shapes[s as usize], &Ray { t_max, ..*ray }) {
                t_max = t;
                best = Some(Hit {
                    t,
                    prim: self.triangle_count + s,
                    b1: 0.0,
                    b2: 0.0,
                });
            }
        }
        best
    }

    /// True when anything lies on the ray in `(0, ray.t_max)`.
    pub fn any_hit(&self, ray: &Ray) -> bool {
        let n_inst = self.instances.len() as u32;
        let hit_tlas = self.tlas.as_ref().is_some_and(|tlas| {
            tlas.any_hit(ray, |item, r| {
                if item < n_inst {
                    let local = self.to_object(item as usize, r);
                    self.instances[item as usize].occluded(&local)
                } else {
                    let s = self.bounded_shapes[(item - n_inst) as usize];
                    shape::intersect(&self.shapes[s as usize], r).is_some()
                }
            })
        });
        hit_tlas
            || self
                .unbounded_shapes
                .iter()
                .any(|&s| shape::intersect(&self.shapes[s as usize], ray).is_some())
    }

    /// [`SceneAccel::closest_hit`] reporting its work to `tally` (the `bvh-cost` view): the
    /// TLAS nodes it enters, the BLAS nodes and triangles of the instances it descends into
    /// ([`prism_bvh::tally`]), and one primitive per analytic shape tested (the unbounded ones
    /// always are). Finds the same hit as the plain query.
    pub fn closest_hit_tallied<T: Tally>(&self, ray: &Ray, tally: &mut T) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        if let Some(tlas) = &self.tlas {
            let n_inst = self.instances.len() as u32;
            tlas.closest_hit_tallied(ray, tally, |item, r, tally| {
                if item < n_inst {
                    let inst = &self.instances[item as usize];
                    let local = self.to_object(item as usize, r);
                    let h = inst.closest_tallied(&local, tally)?;
                    best = Some(Hit {
                        prim: inst.first_prim + h.prim,
                        ..Hit::from(h)
                    });
                    Some(h.t)
                } else {
                    let s = self.bounded_shapes[(item - n_inst) as usize];
                    tally.prims(1);
                    let t = shape::intersect(&self.shapes[s as usize], r)?;
                    best = Some(self.shape_hit(s, t));
                    Some(t)
                }
            });
            if let Some(h) = &best {
                t_max = h.t;
            }
        }
        for &s in &self.unbounded_shapes {
            tally.prims(1);
            if let Some(t) = shape::intersect(&self.shapes[s as usize], &Ray { t_max, ..*ray }) {
                t_max = t;
                best = Some(self.shape_hit(s, t));
            }
        }
        best
    }

    /// The hit record of shape `s` at `t`.
    fn shape_hit(&self, s: u32, t: f32) -> Hit {
        Hit {
            t,
            prim: self.triangle_count + s,
            b1: 0.0,
            b2: 0.0,
        }
    }
}

impl From<prism_bvh::Hit> for Hit {
    /// A BLAS hit, with the mesh's own primitive id.
    fn from(h: prism_bvh::Hit) -> Self {
        Hit {
            t: h.t,
            prim: h.prim,
            b1: h.b1,
            b2: h.b2,
        }
    }
}
