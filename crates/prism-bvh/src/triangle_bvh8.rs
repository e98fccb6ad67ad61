//! [`TriangleBvh8`]: the fast triangle accelerator, 8-wide nodes over 4-wide triangle groups.
//!
//! Built as a BVH2 with the binned SAH whose leaf cost counts blocks of four triangles
//! (`leaf_block = 4`), collapsed into [`Node8`]s ([`crate::wide`]); each BVH2 leaf becomes one
//! leaf lane whose triangles are packed into `⌈n/4⌉` consecutive [`Tri4`] groups. Hot data:
//! the node array (224 bytes a node) and the group array (144 bytes per four triangles); the
//! caller's triangle indices sit in a separate `[u32; 4]` per group, read only for the hit.

use prism_math::{Aabb, Ray, Vec3};

use crate::build::{BuildError, BuildParams};
use crate::bvh::Bvh;
use crate::tri4::{self, Tri4};
use crate::triangle::WatertightRay;
use crate::triangle_bvh::{Hit, RayQuery, Triangle, gather_triangles, triangle_bounds};
use crate::validate::{Seen, ValidateError};
use crate::wide::{Kernel, MAX_LEAF_ITEMS, Node8, Nodes8, collapse, leaf_ref};

/// Triangles a leaf may hold: eight groups of four.
const MAX_LEAF_TRIANGLES: u32 = 4 * MAX_LEAF_ITEMS;

/// An 8-wide BVH over a triangle mesh with SIMD node and triangle tests. Answers exactly like
/// [`crate::TriangleBvh`] and brute force ([`RayQuery`]).
#[derive(Clone, Debug)]
pub struct TriangleBvh8 {
    nodes: Nodes8,
    groups: Vec<Tri4>,
    /// The caller's triangle index of each lane of each group.
    group_prims: Vec<[u32; 4]>,
    kernel: Kernel,
}

impl TriangleBvh8 {
    /// The default build: binned SAH over 16 bins, leaf cost in blocks of 4 triangles, leaves
    /// of up to 16 triangles.
    pub fn params() -> BuildParams {
        BuildParams {
            max_leaf_size: 16,
            leaf_block: 4,
            ..BuildParams::default()
        }
    }

    /// Builds over a triangle soup; `Hit::prim` is an index into `triangles`.
    /// `params.max_leaf_size` must be at most 32.
    pub fn new(triangles: &[Triangle], params: &BuildParams) -> Result<Self, BuildError> {
        if params.max_leaf_size > MAX_LEAF_TRIANGLES {
            return Err(BuildError::InvalidParams(
                "TriangleBvh8 leaves hold at most 32 triangles",
            ));
        }
        crate::build::check(params, triangles.len())?;
        let bounds: Vec<Aabb> = triangles.iter().map(triangle_bounds).collect();
        let bvh2 = Bvh::build(&bounds, params)?;
        Ok(Self::from_bvh2(&bvh2, triangles))
    }

    /// Builds over an indexed mesh; `Hit::prim` is an index into `indices`.
    pub fn from_indexed(
        positions: &[Vec3],
        indices: &[[u32; 3]],
        params: &BuildParams,
    ) -> Result<Self, BuildError> {
        Self::new(&gather_triangles(positions, indices)?, params)
    }

    /// Collapses a BVH2 built over `triangles` (leaves of at most 32).
    fn from_bvh2(bvh2: &Bvh, triangles: &[Triangle]) -> Self {
        let mut groups = Vec::with_capacity(triangles.len() / 3 + 1);
        let mut group_prims = Vec::with_capacity(triangles.len() / 3 + 1);
        let prims = bvh2.prim_indices();
        let nodes = collapse(bvh2, |n| {
            let first = groups.len() as u32;
            let range = &prims[n.left_or_first as usize..(n.left_or_first + n.count) as usize];
            for chunk in range.chunks(4) {
                let mut tris = [[Vec3::ZERO; 3]; 4];
                for (t, &p) in tris.iter_mut().zip(chunk) {
                    *t = triangles[p as usize];
                }
                groups.push(Tri4::pack(&tris[..chunk.len()]));
                group_prims.push(std::array::from_fn(|lane| chunk[lane.min(chunk.len() - 1)]));
            }
            leaf_ref(first, groups.len() as u32 - first)
        });
        Self {
            nodes,
            groups,
            group_prims,
            kernel: Kernel::detect(),
        }
    }

    /// The same accelerator, queried with `kernel` (if this CPU supports it; tests use this to
    /// check the scalar fallback).
    pub fn with_kernel(mut self, kernel: Kernel) -> Self {
        self.kernel = kernel.or_supported();
        self
    }

    /// The kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The nodes, root first.
    pub fn nodes(&self) -> &[Node8] {
        &self.nodes.nodes
    }

    /// The box of all triangles (empty for an empty mesh): what a TLAS over instances of this
    /// mesh transforms.
    pub fn bounds(&self) -> Aabb {
        self.nodes.nodes[0].bounds_union()
    }

    /// The triangle groups, in leaf order.
    pub fn groups(&self) -> &[Tri4] {
        &self.groups
    }

    /// The caller's triangle index for each lane of each group.
    pub fn group_prims(&self) -> &[[u32; 4]] {
        &self.group_prims
    }

    /// Bytes of nodes and triangle data (not counting the struct itself).
    pub fn memory_bytes(&self) -> usize {
        self.nodes.nodes.len() * size_of::<Node8>() + self.groups.len() * (size_of::<Tri4>() + 16)
    }

    /// Moves the triangles (same count and order as at build) and refits: same topology.
    pub fn refit(&mut self, triangles: &[Triangle]) -> Result<(), BuildError> {
        let count = self.triangle_count();
        if triangles.len() != count {
            return Err(BuildError::PrimitiveCountChanged {
                expected: count,
                found: triangles.len(),
            });
        }
        for (g, ids) in self.groups.iter_mut().zip(&self.group_prims) {
            let tris = ids.map(|p| triangles[p as usize]);
            *g = Tri4::pack(&tris);
        }
        let groups = &self.groups;
        self.nodes.refit(|first, count| {
            groups[first as usize..(first + count) as usize]
                .iter()
                .flat_map(|g| (0..4).map(move |l| triangle_bounds(&g.triangle(l))))
                .fold(Aabb::EMPTY, Aabb::union)
        });
        Ok(())
    }

    /// Number of triangles (distinct lanes).
    pub fn triangle_count(&self) -> usize {
        self.group_prims.iter().map(real_lanes).sum()
    }

    /// Checks every invariant ([`ValidateError`]) against `triangles` in the caller's order:
    /// node structure, lane boxes containing child boxes and triangle boxes, each triangle
    /// stored once (spare lanes repeat the lane before them), stored copies equal to the input.
    pub fn validate(&self, triangles: &[Triangle]) -> Result<(), ValidateError> {
        let mut seen = Seen::new(triangles.len());
        let mut groups_seen = vec![false; self.groups.len()];
        self.nodes.validate(|node, lane_box, first, count| {
            let (first, end) = (first as usize, (first + count) as usize);
            if end > self.groups.len() {
                return Err(ValidateError::LeafRangeOutOfBounds {
                    node,
                    first,
                    end,
                    len: self.groups.len(),
                });
            }
            for (gi, seen_before) in groups_seen.iter_mut().enumerate().take(end).skip(first) {
                if std::mem::replace(seen_before, true) {
                    return Err(ValidateError::LeafRangeOutOfBounds {
                        node,
                        first,
                        end,
                        len: self.groups.len(),
                    });
                }
                let (g, ids) = (&self.groups[gi], &self.group_prims[gi]);
                for lane in 0..4 {
                    let p = ids[lane];
                    let tri = g.triangle(lane);
                    if lane < real_lanes(ids) {
                        seen.mark(4 * gi + lane, p)?;
                    } else if tri != g.triangle(lane - 1) {
                        return Err(ValidateError::TriangleMismatch { prim: p });
                    }
                    let want =
                        triangles
                            .get(p as usize)
                            .ok_or(ValidateError::PrimitiveOutOfRange {
                                position: 4 * gi + lane,
                                prim: p,
                                count: triangles.len(),
                            })?;
                    if tri != *want {
                        return Err(ValidateError::TriangleMismatch { prim: p });
                    }
                    if !lane_box.contains_box(&triangle_bounds(&tri)) {
                        return Err(ValidateError::PrimitiveNotContained { node, prim: p });
                    }
                }
            }
            Ok(())
        })?;
        seen.finish()
    }

    #[inline]
    fn hit_from(&self, group: usize, lane: usize, t: f32, b1: f32, b2: f32) -> Hit {
        Hit {
            t,
            prim: self.group_prims[group][lane],
            b1,
            b2,
        }
    }
}

/// Lanes of a group that hold distinct triangles (the rest repeat the last one).
fn real_lanes(ids: &[u32; 4]) -> usize {
    (1..4).find(|&l| ids[l] == ids[l - 1]).unwrap_or(4)
}

impl TriangleBvh8 {
    /// Closest hit with the AVX2 kernels: the whole query is AVX2 code, so the node test, the
    /// leaf closure and the triangle kernel inline into one loop.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn closest_avx2(&self, ray: &Ray) -> Option<Hit> {
        let wray = WatertightRay::new(ray);
        let r4 = tri4::sse::Ray4::new(&wray);
        let mut best: Option<(usize, usize, f32, f32, f32)> = None;
        self.nodes
            .traverse_avx2::<false>(ray, |first, count, t_max| {
                let mut found = false;
                for gi in first as usize..(first + count) as usize {
                    if let Some((lane, t, b1, b2)) =
                        tri4::sse::closest(&self.groups[gi], &r4, *t_max)
                    {
                        *t_max = t;
                        best = Some((gi, lane, t, b1, b2));
                        found = true;
                    }
                }
                found
            });
        best.map(|(g, lane, t, b1, b2)| self.hit_from(g, lane, t, b1, b2))
    }

    /// Any hit with the AVX2 kernels (see [`Self::closest_avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn any_avx2(&self, ray: &Ray) -> bool {
        let wray = WatertightRay::new(ray);
        let r4 = tri4::sse::Ray4::new(&wray);
        self.nodes
            .traverse_avx2::<true>(ray, |first, count, t_max| {
                self.groups[first as usize..(first + count) as usize]
                    .iter()
                    .any(|g| tri4::sse::any(g, &r4, *t_max))
            })
    }
}

impl RayQuery for TriangleBvh8 {
    #[inline]
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if self.kernel == Kernel::Avx2 {
            // SAFETY: `Kernel::Avx2` is only stored when the CPU has AVX2 (`or_supported`,
            // `detect`).
            return unsafe { self.closest_avx2(ray) };
        }
        let wray = WatertightRay::new(ray);
        let mut best: Option<(usize, usize, f32, f32, f32)> = None;
        self.nodes
            .traverse::<false>(ray, Kernel::Scalar, |first, count, t_max| {
                let mut found = false;
                for gi in first as usize..(first + count) as usize {
                    if let Some((lane, t, b1, b2)) =
                        tri4::closest_scalar(&self.groups[gi], &wray, *t_max)
                    {
                        *t_max = t;
                        best = Some((gi, lane, t, b1, b2));
                        found = true;
                    }
                }
                found
            });
        best.map(|(g, lane, t, b1, b2)| self.hit_from(g, lane, t, b1, b2))
    }

    #[inline]
    fn any_hit(&self, ray: &Ray) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self.kernel == Kernel::Avx2 {
            // SAFETY: as in `closest_hit`.
            return unsafe { self.any_avx2(ray) };
        }
        let wray = WatertightRay::new(ray);
        self.nodes
            .traverse::<true>(ray, Kernel::Scalar, |first, count, t_max| {
                self.groups[first as usize..(first + count) as usize]
                    .iter()
                    .any(|g| tri4::any_scalar(g, &wray, *t_max))
            })
    }
}
