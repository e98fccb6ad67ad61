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
//! - Motion (see [`crate::motion_bounds`]): instances and shapes named by a [`Motion`] leave
//!   the TLAS for a second one, the motion TLAS, holding one entry per time segment of each
//!   moving item, bounded over that segment only; an entry whose time range does not hold
//!   `ray.time` is skipped without testing the geometry. A moving instance is intersected in
//!   its object space under its transform interpolated at `ray.time` (its BLAS is
//!   unchanged), a moving shape where its translation puts it at `ray.time`. With nothing
//!   moving there is no motion TLAS and the queries are those of a static scene.
//!
//! Meshes with alpha-masked materials (glTF `MASK`) carry a [`Cutout`] and take the BLAS's
//! filtered queries, which reject candidates in the holes during traversal; solid meshes take
//! the unfiltered kernels.
//!
//! Instances whose transform is the identity are queried with the world ray itself, so meshes
//! given in world space are intersected exactly as a flat loop would (same `t`, bit for bit).
//! Other instances get the ray in object space (`M⁻¹·o`, `M⁻¹·d`, the direction not
//! renormalised, so `t` is the same parameter in both spaces).

use crate::batch_query::DirectGroup;
use crate::cutout::Cutout;
use crate::flat_top::{FlatItem, FlatItems, FlatTop};
use crate::motion_bounds::{MovingBounds, TimeSegment};
use crate::shape;
use prism_bvh::{BuildError, BuildParams, Bvh, RayQuery, Tally, TriangleBvh8};
use prism_core::{Motion, MotionTarget, ShapeGeometry, TransformKey};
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
    /// Whether the BVH holds a single group of at most four triangles (a floor quad, a card):
    /// that group is then tested directly (the 8-wide kernel's set-up and node test cost
    /// more than the triangles).
    direct: bool,
    /// For a direct mesh, its group laid out for the batched queries.
    lanes: Option<Box<DirectGroup>>,
}

impl MeshAccel {
    /// Builds the BVH over `triangles` (object space).
    pub fn build(triangles: Vec<[Vec3; 3]>) -> Result<Self, BuildError> {
        let bvh = TriangleBvh8::new(&triangles, &TriangleBvh8::params())?;
        let direct = bvh.groups().len() == 1;
        let lanes =
            direct.then(|| Box::new(DirectGroup::new(&bvh.groups()[0], &bvh.group_prims()[0])));
        Ok(Self {
            triangles,
            bvh,
            direct,
            lanes,
        })
    }

    /// The closest hit of `ray` (object space): [`TriangleBvh8::closest_hit`], or for a
    /// one-group mesh the same answer from the group alone
    /// ([`TriangleBvh8::group_closest_hit`]: the kernel that tests the single leaf, whose box
    /// test before it is conservative), ties (a ray through the shared edge of a quad) going
    /// to the same triangle.
    #[inline(always)]
    pub fn closest_hit(&self, ray: &Ray) -> Option<prism_bvh::Hit> {
        self.closest_hit_below(ray, ray.t_max)
    }

    /// [`MeshAccel::closest_hit`] of `ray` with `t_max` in place of `ray.t_max`.
    #[inline(always)]
    pub fn closest_hit_below(&self, ray: &Ray, t_max: f32) -> Option<prism_bvh::Hit> {
        if !self.direct {
            return self.bvh.closest_hit(&Ray { t_max, ..*ray });
        }
        let w = prism_bvh::WatertightRay::new(ray);
        self.bvh.group_closest_hit(0, &w, t_max)
    }

    /// Whether anything of the mesh lies on `ray` (object space): [`TriangleBvh8::any_hit`],
    /// directly for a one-group mesh (see [`MeshAccel::closest_hit`]).
    #[inline(always)]
    pub fn any_hit(&self, ray: &Ray) -> bool {
        if !self.direct {
            return self.bvh.any_hit(ray);
        }
        let w = prism_bvh::WatertightRay::new(ray);
        self.bvh.group_any_hit(0, &w, ray.t_max)
    }

    /// For a one-group mesh, that group as the batched queries test it across rays
    /// ([`crate::batch_query`]); `None` for a mesh that keeps its BVH8.
    #[inline(always)]
    pub(crate) fn direct_group(&self) -> Option<&DirectGroup> {
        self.lanes.as_deref()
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
    /// `None` for the identity (and for moving instances, whose transform depends on time).
    object_from_world: Option<Mat4>,
    /// The keyframed `world_from_object` of a moving instance.
    motion: Option<Motion>,
    /// Primitive id of the instance's first triangle.
    first_prim: u32,
    /// The alpha test of a mesh with cut-outs; `None`: every triangle is solid, the BLAS
    /// queries run unfiltered.
    cutout: Option<Cutout>,
}

impl PlacedMesh {
    /// The BLAS's closest hit of `local` (object space), through the cut-outs.
    #[inline(always)]
    fn closest(&self, local: &Ray) -> Option<prism_bvh::Hit> {
        match &self.cutout {
            None => self.mesh.closest_hit(local),
            Some(c) => self
                .mesh
                .bvh
                .closest_hit_filtered(local, |p, b1, b2| c.covered(p, b1, b2)),
        }
    }

    /// Whether the BLAS occludes `local`, through the cut-outs.
    #[inline(always)]
    fn occluded(&self, local: &Ray) -> bool {
        match &self.cutout {
            None => self.mesh.any_hit(local),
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

/// What a motion-TLAS entry moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Moving {
    /// An instance index.
    Instance(u32),
    /// A shape index.
    Shape(u32),
}

/// How the top level bounds moving items over the shutter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MotionParams {
    /// The most time segments (TLAS entries) one moving item gets; 1 gives one box swept over
    /// the whole shutter.
    pub max_segments: u32,
}

impl Default for MotionParams {
    fn default() -> Self {
        Self { max_segments: 64 }
    }
}

/// The world's primitives, in the layout the queries walk.
#[derive(Clone, Debug, Default)]
pub struct SceneAccel {
    instances: Vec<PlacedMesh>,
    /// `first_prim` of every instance, ascending (for [`SceneAccel::locate_triangle`]).
    instance_starts: Vec<u32>,
    shapes: Vec<ShapeGeometry>,
    /// Per shape, its keyframed translation; empty when no shape moves.
    shape_motion: Vec<Option<Motion>>,
    /// TLAS over what stands still: items `0..tlas_instances.len()` are the instances
    /// `tlas_instances[item]`, then `bounded_shapes` entries.
    tlas: Option<Bvh>,
    /// The still instances, in TLAS item order (all of them, in order, when nothing moves).
    tlas_instances: Vec<u32>,
    bounded_shapes: Vec<u32>,
    unbounded_shapes: Vec<u32>,
    /// TLAS over the time segments of what moves: item `i` is `segments[i]`.
    motion_tlas: Option<Bvh>,
    segments: Vec<(TimeSegment, Moving)>,
    /// Whether anything moves (else the queries walk the static path only).
    moving: bool,
    triangle_count: u32,
    /// For a still scene of few items, the flat loop that answers the queries in place of
    /// `tlas` (which is kept for the `bvh-cost` view); see [`crate::flat_top`].
    flat: Option<FlatTop>,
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

/// `g` moved by `d`.
fn translated(g: ShapeGeometry, d: Vec3) -> ShapeGeometry {
    match g {
        ShapeGeometry::Sphere { center, radius } => ShapeGeometry::Sphere {
            center: center + d,
            radius,
        },
        ShapeGeometry::Plane { point, normal } => ShapeGeometry::Plane {
            point: point + d,
            normal,
        },
        ShapeGeometry::Disk {
            center,
            normal,
            radius,
        } => ShapeGeometry::Disk {
            center: center + d,
            normal,
            radius,
        },
        ShapeGeometry::Box { min, max } => ShapeGeometry::Box {
            min: min + d,
            max: max + d,
        },
    }
}

/// The TLAS build parameters: one item per leaf.
fn tlas_params() -> BuildParams {
    BuildParams {
        max_leaf_size: 1,
        ..BuildParams::default()
    }
}

impl SceneAccel {
    /// Builds the top level over placed meshes (each with its transform) and analytic
    /// shapes, all standing still. The meshes' own BVHs are shared, not rebuilt.
    pub fn build(
        instances: &[(Arc<MeshAccel>, Mat4)],
        shapes: Vec<ShapeGeometry>,
    ) -> Result<Self, BuildError> {
        Self::build_moving(instances, shapes, &[], [0.0, 0.0], MotionParams::default())
    }

    /// Builds the top level with `motion` (valid keys, [`MotionTarget::Camera`] ignored) over
    /// the shutter `[open, close]`: the still items go into one TLAS exactly as
    /// [`SceneAccel::build`] would place them, the moving ones into a second TLAS with one
    /// entry per time segment (see [`crate::motion_bounds`]). Queries at any `ray.time` are
    /// exact; the shutter only decides where the segments are fine.
    pub fn build_moving(
        instances: &[(Arc<MeshAccel>, Mat4)],
        shapes: Vec<ShapeGeometry>,
        motion: &[Motion],
        [open, close]: [f32; 2],
        params: MotionParams,
    ) -> Result<Self, BuildError> {
        let mut instance_motion: Vec<Option<Motion>> = vec![None; instances.len()];
        let mut shape_motion: Vec<Option<Motion>> = Vec::new();
        for m in motion {
            match m.target {
                MotionTarget::Camera => {}
                MotionTarget::Instance(i) => {
                    *instance_motion
                        .get_mut(i as usize)
                        .ok_or(BuildError::InvalidParams(
                            "a motion names a missing instance",
                        ))? = Some(m.clone());
                }
                MotionTarget::Shape(i) => {
                    shape_motion.resize(shapes.len(), None);
                    *shape_motion
                        .get_mut(i as usize)
                        .ok_or(BuildError::InvalidParams("a motion names a missing shape"))? =
                        Some(m.clone());
                }
            }
        }
        let mut placed = Vec::with_capacity(instances.len());
        let mut items = Vec::with_capacity(instances.len() + shapes.len());
        let mut tlas_instances = Vec::with_capacity(instances.len());
        let mut segments = Vec::new();
        let mut first_prim = 0u32;
        for (index, ((mesh, world_from_object), motion)) in
            instances.iter().zip(instance_motion).enumerate()
        {
            let identity = *world_from_object == Mat4::IDENTITY;
            if let Some(m) = &motion {
                let local = mesh.bounds();
                let bounds_at = |k: &TransformKey| transform_bounds(&local, &k.matrix());
                let mb = MovingBounds {
                    motion: m,
                    local,
                    bounds_at: &bounds_at,
                };
                let item = Moving::Instance(index as u32);
                segments.extend(
                    mb.segments(open, close, params.max_segments)
                        .into_iter()
                        .map(|s| (s, item)),
                );
            } else {
                tlas_instances.push(index as u32);
                items.push(if identity {
                    mesh.bounds()
                } else {
                    transform_bounds(&mesh.bounds(), world_from_object)
                });
            }
            placed.push(PlacedMesh {
                mesh: Arc::clone(mesh),
                object_from_world: (!identity && motion.is_none())
                    .then(|| world_from_object.inverse()),
                motion,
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
            let Some(local) = shape_bounds(s) else {
                unbounded_shapes.push(i as u32);
                continue;
            };
            match shape_motion.get(i).and_then(Option::as_ref) {
                None => {
                    items.push(local);
                    bounded_shapes.push(i as u32);
                }
                Some(m) => {
                    let bounds_at = |k: &TransformKey| {
                        shape_bounds(&translated(*s, k.translation)).unwrap_or(local)
                    };
                    let mb = MovingBounds {
                        motion: m,
                        local,
                        bounds_at: &bounds_at,
                    };
                    let item = Moving::Shape(i as u32);
                    segments.extend(
                        mb.segments(open, close, params.max_segments)
                            .into_iter()
                            .map(|s| (s, item)),
                    );
                }
            }
        }
        let tlas = if items.is_empty() {
            None
        } else {
            Some(Bvh::build(&items, &tlas_params())?)
        };
        let motion_tlas = if segments.is_empty() {
            None
        } else {
            let boxes: Vec<Aabb> = segments.iter().map(|(s, _)| s.bounds).collect();
            Some(Bvh::build(&boxes, &tlas_params())?)
        };
        let moving = motion_tlas.is_some() || !shape_motion.is_empty();
        let flat = if moving {
            None
        } else {
            flat_top(&shapes, &bounded_shapes, &items)
        };
        Ok(Self {
            instance_starts: placed.iter().map(|p| p.first_prim).collect(),
            instances: placed,
            shapes,
            shape_motion,
            tlas,
            tlas_instances,
            bounded_shapes,
            unbounded_shapes,
            moving,
            motion_tlas,
            segments,
            triangle_count: first_prim,
            flat,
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
    #[inline]
    pub fn locate_triangle(&self, prim: u32) -> (usize, u32) {
        // A scene of one placed mesh needs no search.
        let instance = if self.instance_starts.len() == 1 {
            0
        } else {
            self.instance_starts.partition_point(|&s| s <= prim) - 1
        };
        (instance, prim - self.instances[instance].first_prim)
    }

    /// The mesh of instance `instance`.
    pub fn instance_mesh(&self, instance: usize) -> &MeshAccel {
        &self.instances[instance].mesh
    }

    /// The flat top level, when the queries use one (a still scene of few items).
    #[inline(always)]
    pub(crate) fn flat_top(&self) -> Option<&FlatTop> {
        self.flat.as_ref()
    }

    /// For a still instance given in world space (identity transform) of a solid one-group
    /// mesh: [`MeshAccel::direct_group`] and the instance's first primitive id. Such an
    /// instance is what [`FlatItems::closest`] tests with the world ray itself.
    #[inline(always)]
    pub(crate) fn direct_instance(&self, instance: u32) -> Option<(&DirectGroup, u32)> {
        let placed = &self.instances[instance as usize];
        if placed.object_from_world.is_some() || placed.cutout.is_some() || placed.motion.is_some()
        {
            return None;
        }
        Some((placed.mesh.direct_group()?, placed.first_prim))
    }

    /// The unbounded shapes (infinite planes: `(shape index, point, normal)`), in the order
    /// the queries test them after the top level.
    pub(crate) fn planes(&self) -> impl Iterator<Item = (u32, Vec3, Vec3)> + '_ {
        self.unbounded_shapes
            .iter()
            .filter_map(|&s| match self.shapes[s as usize] {
                ShapeGeometry::Plane { point, normal } => Some((s, point, normal)),
                _ => None,
            })
    }

    /// Whether anything (an instance or a shape) moves.
    pub fn moves(&self) -> bool {
        self.moving
    }

    /// The keyframed `world_from_object` of instance `instance`, when it moves.
    pub fn instance_motion(&self, instance: usize) -> Option<&Motion> {
        self.instances[instance].motion.as_ref()
    }

    /// Shape `shape` where it is at instant `time`.
    #[inline]
    pub fn shape_at(&self, shape: usize, time: f32) -> ShapeGeometry {
        let g = self.shapes[shape];
        match self.shape_motion.get(shape).and_then(Option::as_ref) {
            None => g,
            Some(m) => translated(g, m.at(time).translation),
        }
    }

    /// `ray` in the object space of still instance `instance` (unchanged for identity
    /// instances).
    #[inline(always)]
    fn to_object_still(&self, instance: usize, ray: &Ray) -> Ray {
        match &self.instances[instance].object_from_world {
            None => *ray,
            Some(m) => Ray {
                origin: m.transform_point3(ray.origin),
                dir: m.transform_vector3(ray.dir),
                ..*ray
            },
        }
    }

    /// `ray` in the object space of instance `instance` (unchanged for identity instances); a
    /// moving instance is placed by its transform at `ray.time`.
    #[inline]
    fn to_object(&self, instance: usize, ray: &Ray) -> Ray {
        let placed = &self.instances[instance];
        let transformed = |m: &Mat4| Ray {
            origin: m.transform_point3(ray.origin),
            dir: m.transform_vector3(ray.dir),
            ..*ray
        };
        match &placed.object_from_world {
            Some(m) => transformed(m),
            None => match &placed.motion {
                None => *ray,
                Some(motion) => transformed(&motion.at(ray.time).matrix().inverse()),
            },
        }
    }

    /// Where shape `shape` is for `ray` (its static geometry when no shape moves).
    #[inline]
    fn shape_for<'a>(
        &'a self,
        shape: u32,
        ray: &Ray,
        moved: &'a mut ShapeGeometry,
    ) -> &'a ShapeGeometry {
        if self.shape_motion.is_empty() {
            &self.shapes[shape as usize]
        } else {
            *moved = self.shape_at(shape as usize, ray.time);
            moved
        }
    }

    /// Closest hit of `ray` (world space) with instance `instance`, recorded in `best`.
    #[inline]
    fn hit_instance(&self, instance: usize, ray: &Ray, best: &mut Option<Hit>) -> Option<f32> {
        let local = self.to_object(instance, ray);
        let placed = &self.instances[instance];
        let h = placed.closest(&local)?;
        *best = Some(Hit {
            t: h.t,
            prim: placed.first_prim + h.prim,
            b1: h.b1,
            b2: h.b2,
        });
        Some(h.t)
    }

    /// Closest hit of `ray` with shape `shape`, whose geometry (at `ray.time`) is `geometry`,
    /// recorded in `best`.
    #[inline]
    fn hit_shape(
        &self,
        shape: u32,
        geometry: &ShapeGeometry,
        ray: &Ray,
        best: &mut Option<Hit>,
    ) -> Option<f32> {
        let t = shape::intersect(geometry, ray)?;
        *best = Some(Hit {
            t,
            prim: self.triangle_count + shape,
            b1: 0.0,
            b2: 0.0,
        });
        Some(t)
    }

    /// The nearest hit in `(0, ray.t_max)`, if any, with moving geometry where it is at
    /// `ray.time`. Inlined for the flat top level of small scenes: the hit then stays in
    /// registers (returned through memory, its 16 bytes were written as four floats and read
    /// back as one vector, a store-forwarding stall the profile showed).
    #[inline(always)]
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        match &self.flat {
            Some(flat) => self.closest_hit_flat(flat, ray),
            None => self.closest_hit_tree(ray),
        }
    }

    /// [`SceneAccel::closest_hit`] through the top-level BVHs.
    fn closest_hit_tree(&self, ray: &Ray) -> Option<Hit> {
        if self.moving {
            return self.closest_hit_moving(ray);
        }
        // Nothing moves: the static scene's walk, untouched (TLAS item i is instance i).
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        if let Some(tlas) = &self.tlas {
            let n_inst = self.instances.len() as u32;
            tlas.closest_hit(ray, |item, r| {
                if item < n_inst {
                    let local = self.to_object_still(item as usize, r);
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

    /// [`SceneAccel::closest_hit`] when something moves: the still TLAS, then the motion TLAS
    /// (entries of other times skipped), then the unbounded shapes, at `ray.time`.
    fn closest_hit_moving(&self, ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        if let Some(tlas) = &self.tlas {
            let n_inst = self.tlas_instances.len() as u32;
            tlas.closest_hit(ray, |item, r| {
                if item < n_inst {
                    let instance = self.tlas_instances[item as usize] as usize;
                    self.hit_instance(instance, r, &mut best)
                } else {
                    // Still shapes only: their geometry as given.
                    let s = self.bounded_shapes[(item - n_inst) as usize];
                    self.hit_shape(s, &self.shapes[s as usize], r, &mut best)
                }
            });
            if let Some(h) = &best {
                t_max = h.t;
            }
        }
        if let Some(tlas) = &self.motion_tlas {
            tlas.closest_hit(&Ray { t_max, ..*ray }, |entry, r| {
                let (segment, item) = &self.segments[entry as usize];
                if !segment.contains(r.time) {
                    return None;
                }
                match *item {
                    Moving::Instance(i) => self.hit_instance(i as usize, r, &mut best),
                    Moving::Shape(s) => {
                        self.hit_shape(s, &self.shape_at(s as usize, r.time), r, &mut best)
                    }
                }
            });
            if let Some(h) = &best {
                t_max = h.t;
            }
        }
        let mut moved = ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        };
        for &s in &self.unbounded_shapes {
            let geometry = self.shape_for(s, ray, &mut moved);
            self.hit_shape(s, geometry, &Ray { t_max, ..*ray }, &mut best);
            if let Some(h) = &best {
                t_max = h.t;
            }
        }
        best
    }

    /// True when anything lies on the ray in `(0, ray.t_max)` at `ray.time`. Inlined for the
    /// flat top level, as [`SceneAccel::closest_hit`] (and so that a shadow ray made just
    /// before reaches the test in registers).
    #[inline(always)]
    pub fn any_hit(&self, ray: &Ray) -> bool {
        match &self.flat {
            Some(flat) => self.any_hit_flat(flat, ray),
            None => self.any_hit_tree(ray),
        }
    }

    /// [`SceneAccel::any_hit`] through the top-level BVHs.
    fn any_hit_tree(&self, ray: &Ray) -> bool {
        if self.moving {
            return self.any_hit_moving(ray);
        }
        // Nothing moves: the static scene's walk, untouched.
        let n_inst = self.instances.len() as u32;
        let hit_tlas = self.tlas.as_ref().is_some_and(|tlas| {
            tlas.any_hit(ray, |item, r| {
                if item < n_inst {
                    let local = self.to_object_still(item as usize, r);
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

    /// [`SceneAccel::any_hit`] when something moves.
    fn any_hit_moving(&self, ray: &Ray) -> bool {
        let n_inst = self.tlas_instances.len() as u32;
        let any_instance = |instance: usize, r: &Ray| {
            let local = self.to_object(instance, r);
            self.instances[instance].occluded(&local)
        };
        let hit_tlas = self.tlas.as_ref().is_some_and(|tlas| {
            tlas.any_hit(ray, |item, r| {
                if item < n_inst {
                    any_instance(self.tlas_instances[item as usize] as usize, r)
                } else {
                    // Still shapes only: their geometry as given.
                    let s = self.bounded_shapes[(item - n_inst) as usize];
                    shape::intersect(&self.shapes[s as usize], r).is_some()
                }
            })
        });
        let hit_moving = || {
            self.motion_tlas.as_ref().is_some_and(|tlas| {
                tlas.any_hit(ray, |entry, r| {
                    let (segment, item) = &self.segments[entry as usize];
                    segment.contains(r.time)
                        && match *item {
                            Moving::Instance(i) => any_instance(i as usize, r),
                            Moving::Shape(s) => {
                                shape::intersect(&self.shape_at(s as usize, r.time), r).is_some()
                            }
                        }
                })
            })
        };
        let mut moved = ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        };
        let mut hit_unbounded = || {
            self.unbounded_shapes
                .iter()
                .any(|&s| shape::intersect(self.shape_for(s, ray, &mut moved), ray).is_some())
        };
        hit_tlas || hit_moving() || hit_unbounded()
    }

    /// [`SceneAccel::closest_hit`] reporting its work to `tally` (the `bvh-cost` view): the
    /// TLAS nodes it enters, the BLAS nodes and triangles of the instances it descends into
    /// ([`prism_bvh::tally`]), and one primitive per analytic shape tested (the unbounded ones
    /// always are). Finds the same hit as the plain query.
    pub fn closest_hit_tallied<T: Tally>(&self, ray: &Ray, tally: &mut T) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        let instance_hit = |instance: usize, r: &Ray, tally: &mut T, best: &mut Option<Hit>| {
            let inst = &self.instances[instance];
            let local = self.to_object(instance, r);
            let h = inst.closest_tallied(&local, tally)?;
            *best = Some(Hit {
                prim: inst.first_prim + h.prim,
                ..Hit::from(h)
            });
            Some(h.t)
        };
        let shape_hit = |s: u32, r: &Ray, tally: &mut T, best: &mut Option<Hit>| {
            tally.prims(1);
            let t = shape::intersect(&self.shape_at(s as usize, r.time), r)?;
            *best = Some(self.shape_hit(s, t));
            Some(t)
        };
        if let Some(tlas) = &self.tlas {
            let n_inst = self.tlas_instances.len() as u32;
            tlas.closest_hit_tallied(ray, tally, |item, r, tally| {
                if item < n_inst {
                    instance_hit(
                        self.tlas_instances[item as usize] as usize,
                        r,
                        tally,
                        &mut best,
                    )
                } else {
                    let s = self.bounded_shapes[(item - n_inst) as usize];
                    shape_hit(s, r, tally, &mut best)
                }
            });
            if let Some(h) = &best {
                t_max = h.t;
            }
        }
        if let Some(tlas) = &self.motion_tlas {
            tlas.closest_hit_tallied(&Ray { t_max, ..*ray }, tally, |entry, r, tally| {
                let (segment, item) = &self.segments[entry as usize];
                if !segment.contains(r.time) {
                    return None;
                }
                match *item {
                    Moving::Instance(i) => instance_hit(i as usize, r, tally, &mut best),
                    Moving::Shape(s) => shape_hit(s, r, tally, &mut best),
                }
            });
            if let Some(h) = &best {
                t_max = h.t;
            }
        }
        for &s in &self.unbounded_shapes {
            if let Some(t) = shape_hit(s, &Ray { t_max, ..*ray }, tally, &mut best) {
                t_max = t;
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

/// The flat top level of a still scene over the TLAS items `items` (the instances in order,
/// then the shapes `bounded_shapes`), or `None` when they are too many for it
/// ([`crate::flat_top::MAX_FLAT_ITEMS`]).
fn flat_top(shapes: &[ShapeGeometry], bounded_shapes: &[u32], items: &[Aabb]) -> Option<FlatTop> {
    let n_inst = items.len() - bounded_shapes.len();
    let mut spheres = Vec::new();
    let mut others: Vec<(FlatItem, Aabb)> = (0..n_inst)
        .map(|i| (FlatItem::Instance(i as u32), items[i]))
        .collect();
    for (&s, &bounds) in bounded_shapes.iter().zip(&items[n_inst..]) {
        match shapes[s as usize] {
            ShapeGeometry::Sphere { center, radius } => spheres.push((s, center, radius)),
            _ => others.push((FlatItem::Shape(s), bounds)),
        }
    }
    FlatTop::new(&spheres, &others)
}

/// The queries of a still scene through its flat top level.
impl SceneAccel {
    /// [`SceneAccel::closest_hit`] through `flat`, then the unbounded shapes.
    #[inline(always)]
    fn closest_hit_flat(&self, flat: &FlatTop, ray: &Ray) -> Option<Hit> {
        let mut best = flat.closest_hit(ray, self);
        let mut t_max = best.map_or(ray.t_max, |h| h.t);
        for &s in &self.unbounded_shapes {
            if let Some(t) = shape::intersect(&self.shapes[s as usize], &Ray { t_max, ..*ray }) {
                t_max = t;
                best = Some(self.shape_hit(s, t));
            }
        }
        best
    }

    /// [`SceneAccel::any_hit`] through `flat`, then the unbounded shapes.
    #[inline(always)]
    fn any_hit_flat(&self, flat: &FlatTop, ray: &Ray) -> bool {
        flat.any_hit(ray, self)
            || self
                .unbounded_shapes
                .iter()
                .any(|&s| shape::intersect(&self.shapes[s as usize], ray).is_some())
    }
}

/// The items of the flat top level are the still instances and the bounded shapes. Every
/// method always inlined: called, their rays and answers went through memory (for the floor
/// of the default scene, on a third of all rays).
impl FlatItems for SceneAccel {
    type Hit = Hit;

    #[inline(always)]
    fn sphere(&self, shape: u32, t: f32) -> Hit {
        self.shape_hit(shape, t)
    }

    #[inline(always)]
    fn closest(&self, item: FlatItem, ray: &Ray, t_max: f32) -> Option<(f32, Hit)> {
        match item {
            FlatItem::Instance(i) => {
                let placed = &self.instances[i as usize];
                let h = match (&placed.object_from_world, &placed.cutout) {
                    // The world ray itself, with `t_max` beside it.
                    (None, None) => placed.mesh.closest_hit_below(ray, t_max)?,
                    _ => placed.closest(&Ray {
                        t_max,
                        ..self.to_object_still(i as usize, ray)
                    })?,
                };
                let hit = Hit {
                    prim: placed.first_prim + h.prim,
                    ..Hit::from(h)
                };
                Some((h.t, hit))
            }
            FlatItem::Shape(s) => {
                let t = shape::intersect(&self.shapes[s as usize], &Ray { t_max, ..*ray })?;
                Some((t, self.shape_hit(s, t)))
            }
        }
    }

    #[inline(always)]
    fn occluded(&self, item: FlatItem, ray: &Ray) -> bool {
        match item {
            FlatItem::Instance(i) => {
                let local = self.to_object_still(i as usize, ray);
                self.instances[i as usize].occluded(&local)
            }
            FlatItem::Shape(s) => shape::intersect(&self.shapes[s as usize], ray).is_some(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use prism_math::Quat;

    mod small_mesh {
        use super::*;
        use proptest::prelude::*;

        /// A hit as bits, so that the comparison is exact (and NaN-proof).
        fn bits(h: Option<prism_bvh::Hit>) -> Option<(u32, u32, u32, u32)> {
            h.map(|h| (h.t.to_bits(), h.prim, h.b1.to_bits(), h.b2.to_bits()))
        }

        fn vec3() -> impl Strategy<Value = Vec3> {
            (-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
        }

        /// Meshes of one to four triangles: a floor quad (two triangles on a shared
        /// diagonal), a fan of `n` triangles around a shared vertex, or loose triangles.
        fn mesh() -> impl Strategy<Value = Vec<[Vec3; 3]>> {
            let quad = (0.1f32..10.0, -1.0f32..1.0).prop_map(|(s, y)| {
                let c = [(-s, -s), (s, -s), (s, s), (-s, s)].map(|(x, z)| Vec3::new(x, y, z));
                vec![[c[0], c[1], c[2]], [c[0], c[2], c[3]]]
            });
            let fan = (vec3(), prop::collection::vec(vec3(), 2..=5))
                .prop_map(|(hub, rim)| rim.windows(2).map(|w| [hub, w[0], w[1]]).collect());
            let loose = prop::collection::vec((vec3(), vec3(), vec3()), 1..=4)
                .prop_map(|t| t.into_iter().map(|(a, b, c)| [a, b, c]).collect());
            prop_oneof![quad, fan, loose]
        }

        proptest! {
            /// The direct loop of a one-group mesh answers exactly as its BVH8: the same
            /// triangle, `t` and barycentrics bit for bit, also for rays aimed at a point of
            /// an edge or a vertex that triangles share, where `t` ties.
            #[test]
            fn direct_loop_matches_the_bvh8(
                tris in mesh(),
                origin in (-8.0f32..8.0, -8.0f32..8.0, -8.0f32..8.0),
                dir in vec3(),
                target in (0usize..4, 0usize..3, 0.0f32..=1.0, 0u8..3),
                t_max in prop_oneof![Just(f32::INFINITY), 0.5f32..20.0],
            ) {
                let mesh = MeshAccel::build(tris.clone()).unwrap();
                prop_assert!(mesh.direct, "{} triangles in one group", tris.len());
                let origin = Vec3::new(origin.0, origin.1, origin.2);
                let (tri, edge, s, aim) = target;
                let [a, b, c] = tris[tri % tris.len()];
                let (p, q) = [(a, b), (b, c), (c, a)][edge];
                // Aim at a point of an edge (shared in quads and fans), at a vertex, or
                // along a random direction.
                let dir = match aim {
                    0 => p + s * (q - p) - origin,
                    1 => p - origin,
                    _ => dir,
                };
                prop_assume!(dir.length_squared() > 1e-12);
                let ray = Ray { t_max, ..Ray::new(origin, dir) };
                prop_assert_eq!(bits(mesh.closest_hit(&ray)), bits(mesh.bvh.closest_hit(&ray)));
                prop_assert_eq!(mesh.any_hit(&ray), mesh.bvh.any_hit(&ray));
            }
        }

        #[test]
        fn larger_meshes_keep_the_bvh8() {
            let tris: Vec<[Vec3; 3]> = (0..5)
                .map(|i| {
                    let x = i as f32;
                    [
                        Vec3::new(x, 0.0, 0.0),
                        Vec3::new(x + 1.0, 0.0, 0.0),
                        Vec3::new(x, 1.0, 0.0),
                    ]
                })
                .collect();
            assert!(!MeshAccel::build(tris).unwrap().direct);
        }

        #[test]
        fn a_ray_down_the_quad_diagonal_takes_the_bvh8s_triangle() {
            let c = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .map(|(x, z)| Vec3::new(x, 0.0, z));
            let mesh = MeshAccel::build(vec![[c[0], c[1], c[2]], [c[0], c[2], c[3]]]).unwrap();
            for s in [-0.75f32, -0.3, 0.0, 0.2, 0.6] {
                let ray = Ray::new(Vec3::new(s, 3.0, s), Vec3::NEG_Y);
                let direct = mesh.closest_hit(&ray).expect("the diagonal is on the quad");
                assert_eq!(bits(Some(direct)), bits(mesh.bvh.closest_hit(&ray)), "{s}");
            }
        }
    }

    mod flat_top {
        use super::*;
        use proptest::prelude::*;

        /// A small still scene: spheres (one resting on the floor, two touching each other),
        /// a floor quad given in world space, a rotated and scaled instance of it, a box, a
        /// disk and, when `plane`, an infinite plane below everything.
        fn scene(spheres: &[(Vec3, f32)], plane: bool) -> SceneAccel {
            let c = [(-4.0, -4.0), (4.0, -4.0), (4.0, 4.0), (-4.0, 4.0)]
                .map(|(x, z)| Vec3::new(x, 0.0, z));
            let quad =
                Arc::new(MeshAccel::build(vec![[c[0], c[1], c[2]], [c[0], c[2], c[3]]]).unwrap());
            let placed = Mat4::from_scale_rotation_translation(
                Vec3::splat(0.5),
                Quat::from_rotation_x(1.1),
                Vec3::new(1.0, 2.0, -1.0),
            );
            let mut shapes: Vec<ShapeGeometry> = spheres
                .iter()
                .map(|&(center, radius)| ShapeGeometry::Sphere { center, radius })
                .collect();
            shapes.push(ShapeGeometry::Sphere {
                center: Vec3::new(0.0, 1.0, 0.0),
                radius: 1.0,
            });
            shapes.push(ShapeGeometry::Sphere {
                center: Vec3::new(2.0, 1.0, 0.0),
                radius: 1.0,
            });
            shapes.push(ShapeGeometry::Box {
                min: Vec3::new(-3.0, 0.0, 1.0),
                max: Vec3::new(-2.0, 1.5, 2.0),
            });
            shapes.push(ShapeGeometry::Disk {
                center: Vec3::new(0.0, 3.0, -2.0),
                normal: Vec3::new(0.0, 0.6, 0.8),
                radius: 0.7,
            });
            if plane {
                shapes.push(ShapeGeometry::Plane {
                    point: Vec3::new(0.0, -0.5, 0.0),
                    normal: Vec3::Y,
                });
            }
            let instances = [(Arc::clone(&quad), Mat4::IDENTITY), (quad, placed)];
            SceneAccel::build(&instances, shapes).unwrap()
        }

        fn vec3(r: f32) -> impl Strategy<Value = Vec3> {
            (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vec3::new(x, y, z))
        }

        fn bits(h: Option<Hit>) -> Option<(u32, u32, u32, u32)> {
            h.map(|h| (h.t.to_bits(), h.prim, h.b1.to_bits(), h.b2.to_bits()))
        }

        proptest! {
            /// The flat top level finds what the BVH2 top level finds: the same primitive,
            /// `t` and barycentrics bit for bit, and the same occlusion; where the primitives
            /// differ, both hit at exactly the same `t` (an exact tie, which each breaks in
            /// its own order).
            #[test]
            fn flat_top_level_matches_the_bvh2(
                spheres in prop::collection::vec((vec3(3.0), 0.1f32..1.5), 0..9),
                plane in any::<bool>(),
                origin in vec3(8.0),
                aim in vec3(4.0),
                t_max in prop_oneof![Just(f32::INFINITY), 0.5f32..20.0],
            ) {
                let accel = scene(&spheres, plane);
                prop_assert!(accel.flat.is_some());
                let mut tlas = accel.clone();
                tlas.flat = None;
                let dir = aim - origin;
                prop_assume!(dir.length_squared() > 1e-6);
                for dir in [dir, dir.normalize()] {
                    let ray = Ray { t_max, ..Ray::new(origin, dir) };
                    let (flat, bvh) = (accel.closest_hit(&ray), tlas.closest_hit(&ray));
                    match (flat, bvh) {
                        (Some(a), Some(b)) if a.prim != b.prim => {
                            prop_assert_eq!(a.t.to_bits(), b.t.to_bits())
                        }
                        _ => prop_assert_eq!(bits(flat), bits(bvh)),
                    }
                    prop_assert_eq!(accel.any_hit(&ray), tlas.any_hit(&ray));
                }
            }
        }

        #[test]
        fn rays_at_the_contact_points_and_the_quad_diagonal_agree() {
            let accel = scene(&[], false);
            let mut tlas = accel.clone();
            tlas.flat = None;
            // Down onto the sphere resting on the floor, onto the point where the two
            // spheres touch, along the floor's shared diagonal, and grazing.
            let rays = [
                Ray::new(Vec3::new(0.0, 5.0, 0.0), Vec3::NEG_Y),
                Ray::new(Vec3::new(1.0, 1.0, 5.0), Vec3::NEG_Z),
                Ray::new(Vec3::new(-3.0, 2.0, -3.0), Vec3::new(0.1, -1.0, 0.1)),
                Ray::new(Vec3::new(-9.0, 0.0, 0.5), Vec3::X),
                Ray::new(Vec3::new(0.0, 2.0, 9.0), Vec3::new(0.0, 0.0, -1.0)),
            ];
            for ray in rays {
                assert_eq!(bits(accel.closest_hit(&ray)), bits(tlas.closest_hit(&ray)));
                assert_eq!(accel.any_hit(&ray), tlas.any_hit(&ray));
            }
        }

        #[test]
        fn too_many_items_keep_the_bvh2() {
            let spheres: Vec<(Vec3, f32)> = (0..20)
                .map(|i| (Vec3::new(i as f32 * 3.0, 0.0, 0.0), 1.0))
                .collect();
            assert!(scene(&spheres, false).flat.is_none());
        }
    }

    /// A sphere of radius 0.5 crossing 10 units along x over the shutter `[0, 1]`.
    fn fast_sphere(max_segments: u32) -> SceneAccel {
        let motion = Motion {
            target: MotionTarget::Shape(0),
            keys: [0.0, 1.0]
                .map(|t| TransformKey {
                    time: t,
                    translation: Vec3::new(10.0 * t, 0.0, 0.0),
                    rotation: Quat::IDENTITY,
                    scale: Vec3::ONE,
                })
                .to_vec(),
        };
        let sphere = ShapeGeometry::Sphere {
            center: Vec3::ZERO,
            radius: 0.5,
        };
        SceneAccel::build_moving(
            &[],
            vec![sphere],
            &[motion],
            [0.0, 1.0],
            MotionParams { max_segments },
        )
        .unwrap()
    }

    /// Rays down −z on a 0.05 grid over `[−2, 12] × [−2, 2]`, at times spread over the
    /// shutter by the golden ratio (a deterministic, evenly spread sequence).
    fn grid_rays() -> Vec<Ray> {
        let mut rays = Vec::new();
        for j in 0..80 {
            for i in 0..280 {
                let n = rays.len() as f32;
                let o = Vec3::new(
                    -2.0 + 0.05 * (i as f32 + 0.5),
                    -2.0 + 0.05 * (j as f32 + 0.5),
                    5.0,
                );
                rays.push(Ray::new(o, Vec3::NEG_Z).at_time((n * 0.618_034).fract()));
            }
        }
        rays
    }

    /// Per ray: motion-TLAS entries reached (leaf visits) and geometry tests made (entries
    /// whose time range holds the ray's time), the same walk [`SceneAccel::closest_hit`]
    /// makes, counted.
    fn tally(accel: &SceneAccel, rays: &[Ray]) -> (f64, f64, usize) {
        let (mut reached, mut tested, mut hits) = (0usize, 0usize, 0usize);
        let tlas = accel.motion_tlas.as_ref().unwrap();
        for ray in rays {
            let mut best = None;
            tlas.closest_hit(ray, |entry, r| {
                reached += 1;
                let (segment, item) = &accel.segments[entry as usize];
                if !segment.contains(r.time) {
                    return None;
                }
                tested += 1;
                let Moving::Shape(s) = *item else {
                    unreachable!()
                };
                accel.hit_shape(s, &accel.shape_at(s as usize, r.time), r, &mut best)
            });
            hits += usize::from(best.is_some());
            assert_eq!(
                best,
                accel.closest_hit(ray),
                "the tally walks as the query does"
            );
        }
        let n = rays.len() as f64;
        (reached as f64 / n, tested as f64 / n, hits)
    }

    /// The figures for docs/design.md ("Motion blur"): run with `--nocapture` to see them.
    #[test]
    fn time_segments_test_far_fewer_candidates_than_one_swept_box() {
        let rays = grid_rays();
        let swept = fast_sphere(1);
        let segmented = fast_sphere(MotionParams::default().max_segments);
        assert_eq!(swept.segments.len(), 1);
        let (s_reached, s_tested, s_hits) = tally(&swept, &rays);
        let (m_reached, m_tested, m_hits) = tally(&segmented, &rays);
        eprintln!(
            "fast sphere (r 0.5, travel 10), {} rays: swept box: {s_reached:.4} entries reached, \
             {s_tested:.4} sphere tests per ray; {} segments: {m_reached:.4} entries reached, \
             {m_tested:.4} sphere tests per ray; hit rate {:.4}",
            rays.len(),
            segmented.segments.len(),
            s_hits as f64 / rays.len() as f64
        );
        assert_eq!(s_hits, m_hits, "same hits either way");
        assert!(m_tested * 5.0 < s_tested, "{m_tested} vs {s_tested}");
    }

    #[test]
    fn the_motion_tlas_is_valid_and_queries_match_the_still_scene_at_each_time() {
        let accel = fast_sphere(64);
        let boxes: Vec<Aabb> = accel.segments.iter().map(|(s, _)| s.bounds).collect();
        accel
            .motion_tlas
            .as_ref()
            .unwrap()
            .validate(&boxes)
            .unwrap();
        for ray in grid_rays().iter().step_by(7) {
            let x = 10.0 * ray.time;
            let still = SceneAccel::build(
                &[],
                vec![ShapeGeometry::Sphere {
                    center: Vec3::new(x, 0.0, 0.0),
                    radius: 0.5,
                }],
            )
            .unwrap();
            assert_eq!(accel.closest_hit(ray), still.closest_hit(ray));
            assert_eq!(accel.any_hit(ray), still.any_hit(ray));
        }
    }
}
