//! [`TriangleBvh8`]: the fast triangle accelerator, 8-wide nodes over 4-wide triangle groups.
//!
//! Built as a BVH2 with the binned SAH whose leaf cost counts blocks of four triangles
//! (`leaf_block = 4`), collapsed into [`Node8`]s by the SAH-optimal cut ([`crate::wide_sah`]);
//! each BVH2 leaf becomes one leaf lane (or, with [`WideLeaves::Chosen`], the collapse makes
//! lanes of whole subtrees of a BVH2 built to smaller leaves), whose triangles are packed
//! into `⌈n/4⌉` consecutive [`Tri4`] groups. Hot data:
//! the node array (256 bytes a node) and the group array (144 bytes per four triangles); the
//! caller's triangle indices sit in a separate `[u32; 4]` per group, read only for the hit.

use prism_math::{Aabb, Ray, Vec3};

use crate::build::{BuildError, BuildParams, BuildQuality, WideLeaves};
use crate::bvh::Bvh;
#[cfg(target_arch = "x86_64")]
use crate::tally::Lanes;
use crate::tally::Tally;
use crate::tri4::{self, Tri4};
use crate::triangle::{WatertightRay, intersect_triangle};
use crate::triangle_bvh::{Hit, RayQuery, Triangle, gather_triangles, triangle_bounds};
use crate::validate::{Seen, ValidateError};
use crate::wide::{Collapse, Kernel, MAX_LEAF_ITEMS, Node8, Nodes8, collapse, leaf_ref};
use crate::wide_sah::LeafTerm;

/// Whether the AVX2 kernels may use the FMA box test on this CPU.
fn fma_detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    return crate::kernel8::fma_detected();
    #[cfg(not(target_arch = "x86_64"))]
    false
}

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
    /// The AVX2 kernels test boxes in the FMA form (the CPU has FMA3; see [`crate::raybox`]).
    fma: bool,
    /// Triangles built over (references may outnumber them with spatial splits).
    triangles: usize,
    /// Built with spatial splits: a triangle may sit in several leaves, each lane box bounding
    /// the part of it below.
    spatial: bool,
}

impl TriangleBvh8 {
    /// The default build: binned SAH over 16 bins, leaf cost in blocks of 4 triangles, leaves
    /// of up to 8 triangles (two groups; with the SAH collapse of `wide_sah.rs` this tests
    /// fewer groups per ray than leaves of 16, for as many node tests: crate README, "Issue 3,
    /// eighth round"). Leaves of 4 are 3 % faster for one-ray bunny diffuse and Sponza
    /// primary rays but 5–8 % slower for Sponza shadow rays (one-ray and packets) and bunny ×16
    /// primary packets: "Issue 3, ninth round (lead)".
    pub fn params() -> BuildParams {
        BuildParams {
            max_leaf_size: 8,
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
        // Where the collapse chooses the leaves, the BVH2 goes down to smaller ones.
        let (bvh2_params, term) = match params.wide_leaves {
            WideLeaves::Bvh2 => (params.clone(), None),
            WideLeaves::Chosen {
                bvh2_leaf_size,
                group_cost,
            } => (
                BuildParams {
                    max_leaf_size: bvh2_leaf_size,
                    wide_leaves: WideLeaves::Bvh2,
                    ..params.clone()
                },
                Some(LeafTerm {
                    max: params.max_leaf_size,
                    block: 4,
                    group_cost,
                }),
            ),
        };
        let spatial = params.quality == BuildQuality::High;
        let bvh2 = if spatial {
            Bvh::from_built(crate::sbvh::build(triangles, &bvh2_params))
        } else {
            Bvh::build_triangles(triangles, &bvh2_params)?
        };
        Ok(Self::from_bvh2(&bvh2, term, spatial, triangles))
    }

    /// Builds over an indexed mesh; `Hit::prim` is an index into `indices`.
    pub fn from_indexed(
        positions: &[Vec3],
        indices: &[[u32; 3]],
        params: &BuildParams,
    ) -> Result<Self, BuildError> {
        Self::new(&gather_triangles(positions, indices)?, params)
    }

    /// Collapses a BVH2 built over `triangles` (leaves of at most 32, no triangle twice in
    /// one leaf) by the SAH cut; with `term` the collapse also makes leaf lanes of whole
    /// subtrees of at most `term.max ≤ 32` references. After `spatial` splits such a subtree
    /// may hold a triangle twice: its lane keeps one.
    fn from_bvh2(
        bvh2: &Bvh,
        term: Option<LeafTerm>,
        spatial: bool,
        triangles: &[Triangle],
    ) -> Self {
        let mut groups = crate::hugepage::vec_with_capacity(triangles.len() / 3 + 1);
        let mut group_prims = crate::hugepage::vec_with_capacity(triangles.len() / 3 + 1);
        let prims = bvh2.prim_indices();
        let mut unique = Vec::with_capacity(MAX_LEAF_TRIANGLES as usize);
        let nodes = collapse(bvh2, Collapse::Sah(term), |first_prim, count| {
            let first = groups.len() as u32;
            let mut range = &prims[first_prim as usize..(first_prim + count) as usize];
            if spatial && term.is_some() {
                unique.clear();
                for &p in range {
                    if !unique.contains(&p) {
                        unique.push(p);
                    }
                }
                range = &unique;
            }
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
            fma: fma_detected(),
            triangles: triangles.len(),
            spatial,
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

    /// Whether the tree was built with spatial splits ([`BuildQuality::High`]).
    pub fn has_spatial_splits(&self) -> bool {
        self.spatial
    }

    /// Triangle references in the leaves: [`Self::triangle_count`] for the fast build, more
    /// where spatial splits put a triangle into several leaves.
    pub fn reference_count(&self) -> usize {
        self.group_prims.iter().map(real_lanes).sum()
    }

    /// Bytes of nodes and triangle data (not counting the struct itself).
    pub fn memory_bytes(&self) -> usize {
        self.nodes.nodes.len() * size_of::<Node8>() + self.groups.len() * (size_of::<Tri4>() + 16)
    }

    /// Moves the triangles (same count and order as at build) and refits: same topology.
    /// After spatial splits, lane boxes become the boxes of whole triangles (still correct,
    /// no longer clipped).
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

    /// Number of triangles built over.
    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// Checks every invariant ([`ValidateError`]) against `triangles` in the caller's order:
    /// node structure, lane boxes containing child boxes and triangle boxes, each triangle
    /// stored once (spare lanes repeat the lane before them), stored copies equal to the input.
    ///
    /// With spatial splits a triangle is stored at least once, at most once per leaf, and each
    /// lane box holds a part of it: the box meets the triangle's box, and the lane boxes of
    /// its leaves together contain its vertices, edge midpoints and centroid
    /// ([`ValidateError::TriangleNotCovered`] otherwise).
    pub fn validate(&self, triangles: &[Triangle]) -> Result<(), ValidateError> {
        let mut seen = Seen::new(triangles.len());
        // With spatial splits: which of the seven sample points of each triangle some lane
        // box holding it contains.
        let mut covered = vec![0u8; if self.spatial { triangles.len() } else { 0 }];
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
                        if self.spatial {
                            seen.mark_again(4 * gi + lane, p)?;
                            if ids[..lane].contains(&p) {
                                return Err(ValidateError::PrimitiveReferencedTwice { prim: p });
                            }
                        } else {
                            seen.mark(4 * gi + lane, p)?;
                        }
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
                    let tri_box = triangle_bounds(&tri);
                    if self.spatial {
                        let meet =
                            Aabb::new(lane_box.min.max(tri_box.min), lane_box.max.min(tri_box.max));
                        if meet.is_empty() && !tri_box.is_empty() {
                            return Err(ValidateError::PrimitiveNotContained { node, prim: p });
                        }
                        for (k, point) in sample_points(&tri).into_iter().enumerate() {
                            // The points are rounded: within 2⁻²¹ of their magnitude counts
                            // (clipped boxes are widened by 2⁻²⁰, see `sbvh::split_box`).
                            let tol = point.abs() * (1.0 / (1 << 21) as f32);
                            let grown = Aabb::new(lane_box.min - tol, lane_box.max + tol);
                            if grown.contains(point) {
                                covered[p as usize] |= 1 << k;
                            }
                        }
                    } else if !lane_box.contains_box(&tri_box) {
                        return Err(ValidateError::PrimitiveNotContained { node, prim: p });
                    }
                }
            }
            Ok(())
        })?;
        seen.finish()?;
        for (p, (&c, t)) in covered.iter().zip(triangles).enumerate() {
            // A triangle with a NaN corner has an empty box and is never hit: nothing to cover.
            if c != 0x7F && !triangle_bounds(t).is_empty() && !t.iter().any(|v| v.is_nan()) {
                return Err(ValidateError::TriangleNotCovered { prim: p as u32 });
            }
        }
        Ok(())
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

    /// The closest hit of `ray` in `(0, t_max)` among the triangles of group `group` alone,
    /// without traversal: for meshes of one group (a quad, a card), where the node test costs
    /// more than the triangles. The group is tested as a leaf of [`RayQuery::closest_hit`]
    /// tests it (the same kernel: SIMD where the CPU has AVX2, bit-identical to the scalar
    /// one; ties to the lowest lane), so the answer is that of the traversal whenever the
    /// traversal reaches the leaf. Always inlined, so that its hit stays in registers.
    #[inline(always)]
    pub fn group_closest_hit(&self, group: usize, ray: &WatertightRay, t_max: f32) -> Option<Hit> {
        let g = &self.groups[group];
        #[cfg(target_arch = "x86_64")]
        if self.kernel == Kernel::Avx2 {
            // SAFETY: `Kernel::Avx2` is only stored when the CPU has AVX2 (`or_supported`,
            // `detect`).
            let h = unsafe { tri4::sse::closest_one(g, ray, t_max) };
            return h.map(|(lane, t, b1, b2)| self.hit_from(group, lane, t, b1, b2));
        }
        tri4::closest_scalar(g, ray, t_max)
            .map(|(lane, t, b1, b2)| self.hit_from(group, lane, t, b1, b2))
    }

    /// Whether some triangle of group `group` lies on `ray` in `(0, t_max)`, without
    /// traversal (see [`TriangleBvh8::group_closest_hit`]).
    #[inline(always)]
    pub fn group_any_hit(&self, group: usize, ray: &WatertightRay, t_max: f32) -> bool {
        let g = &self.groups[group];
        #[cfg(target_arch = "x86_64")]
        if self.kernel == Kernel::Avx2 {
            // SAFETY: as in `group_closest_hit`.
            return unsafe { group_any_avx2(g, ray, t_max) };
        }
        tri4::any_scalar(g, ray, t_max)
    }
}

/// [`tri4::sse::any`] for one ray prepared here.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn group_any_avx2(g: &Tri4, ray: &WatertightRay, t_max: f32) -> bool {
    tri4::sse::any(g, &tri4::sse::Ray4::new(ray), t_max)
}

/// A triangle's vertices, edge midpoints and centroid: the points [`TriangleBvh8::validate`]
/// finds in the lane boxes of a triangle's leaves after spatial splits.
fn sample_points(t: &Triangle) -> [Vec3; 7] {
    let [a, b, c] = *t;
    [
        a,
        b,
        c,
        0.5 * (a + b),
        0.5 * (b + c),
        0.5 * (c + a),
        // Exact in a coordinate the three vertices share (flat triangles).
        a + (b - a) / 3.0 + (c - a) / 3.0,
    ]
}

/// Lanes of a group that hold distinct triangles (the rest repeat the last one).
pub(crate) fn real_lanes(ids: &[u32; 4]) -> usize {
    (1..4).find(|&l| ids[l] == ids[l - 1]).unwrap_or(4)
}

impl TriangleBvh8 {
    /// Closest hit with the AVX2 kernels: [`crate::kernel8`] when the tree's stack need fits
    /// its stack (every tree but pathological ones), else the generic traversal with the AVX2
    /// node test and the leaf closure inlined.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn closest_avx2(&self, ray: &Ray) -> Option<Hit> {
        if self.nodes.stack_need < crate::kernel8::STACK {
            let (g, lane, t, b1, b2) =
                crate::kernel8::closest(&self.nodes.nodes, &self.groups, ray, &mut ())?;
            return Some(self.hit_from(g as usize, lane as usize, t, b1, b2));
        }
        self.closest_avx2_generic(ray)
    }

    /// [`Self::closest_avx2`] with the FMA box test ([`crate::kernel8::closest_fma`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn closest_avx2_fma(&self, ray: &Ray) -> Option<Hit> {
        if self.nodes.stack_need < crate::kernel8::STACK {
            let (g, lane, t, b1, b2) =
                crate::kernel8::closest_fma(&self.nodes.nodes, &self.groups, ray)?;
            return Some(self.hit_from(g as usize, lane as usize, t, b1, b2));
        }
        self.closest_avx2_generic(ray)
    }

    /// [`Self::closest_avx2`] through the generic traversal ([`Nodes8::traverse_avx2`]), whose
    /// stack has no fixed capacity.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn closest_avx2_generic(&self, ray: &Ray) -> Option<Hit> {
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
        if self.nodes.stack_need < crate::kernel8::STACK {
            return crate::kernel8::any(&self.nodes.nodes, &self.groups, ray);
        }
        self.any_avx2_generic(ray)
    }

    /// [`Self::any_avx2`] with the FMA box test ([`crate::kernel8::any_fma`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn any_avx2_fma(&self, ray: &Ray) -> bool {
        if self.nodes.stack_need < crate::kernel8::STACK {
            return crate::kernel8::any_fma(&self.nodes.nodes, &self.groups, ray);
        }
        self.any_avx2_generic(ray)
    }

    /// [`Self::any_avx2`] through the generic traversal.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn any_avx2_generic(&self, ray: &Ray) -> bool {
        let wray = WatertightRay::new(ray);
        let r4 = tri4::sse::Ray4::new(&wray);
        self.nodes
            .traverse_avx2::<true>(ray, |first, count, t_max| {
                self.groups[first as usize..(first + count) as usize]
                    .iter()
                    .any(|g| tri4::sse::any(g, &r4, *t_max))
            })
    }

    /// [`Self::closest_hit_tallied`] with the flat-stack AVX2 kernel.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn closest_avx2_tallied<T: Tally>(&self, ray: &Ray, tally: &mut T) -> Option<Hit> {
        let lanes = &mut Lanes {
            tally,
            lanes: &self.group_prims,
        };
        // The subtract form: the counts are those of the scalar kernel, the same on every CPU.
        let (g, lane, t, b1, b2) =
            crate::kernel8::closest(&self.nodes.nodes, &self.groups, ray, lanes)?;
        Some(self.hit_from(g as usize, lane as usize, t, b1, b2))
    }
}

impl TriangleBvh8 {
    /// [`RayQuery::closest_hit`] reporting its work to `tally`: each node visited, and the
    /// real triangles of each group tested (see [`crate::tally`]). The same hit as the plain
    /// query; the same counts with every kernel (they visit the same nodes in the same order).
    pub fn closest_hit_tallied<T: Tally>(&self, ray: &Ray, tally: &mut T) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if self.kernel == Kernel::Avx2 && self.nodes.stack_need < crate::kernel8::STACK {
            // SAFETY: `Kernel::Avx2` is only stored when the CPU has AVX2.
            return unsafe { self.closest_avx2_tallied(ray, tally) };
        }
        let wray = WatertightRay::new(ray);
        let mut best: Option<(usize, usize, f32, f32, f32)> = None;
        self.nodes.traverse_tallied::<false, T>(
            ray,
            Kernel::Scalar,
            tally,
            |first, count, t_max, tally| {
                let mut found = false;
                for gi in first as usize..(first + count) as usize {
                    tally.prims(real_lanes(&self.group_prims[gi]) as u32);
                    if let Some((lane, t, b1, b2)) =
                        tri4::closest_scalar(&self.groups[gi], &wray, *t_max)
                    {
                        *t_max = t;
                        best = Some((gi, lane, t, b1, b2));
                        found = true;
                    }
                }
                found
            },
        );
        best.map(|(g, lane, t, b1, b2)| self.hit_from(g, lane, t, b1, b2))
    }
}

/// Candidate-hit filters (alpha tests): a mesh whose triangles all exist takes the plain
/// queries and pays nothing; a mesh with cut-outs takes these, which test each triangle of a
/// leaf with the scalar kernel (bit-identical to the SIMD one) so that a rejected candidate
/// never hides the next one behind it, in the same group or elsewhere.
impl TriangleBvh8 {
    /// The closest hit whose `accept(prim, b1, b2)` is true (`prim` in the caller's order,
    /// `b1`, `b2` the barycentrics of the candidate). `accept` is called for every candidate
    /// closer than the closest accepted so far, in no particular order.
    pub fn closest_hit_filtered(
        &self,
        ray: &Ray,
        accept: impl FnMut(u32, f32, f32) -> bool,
    ) -> Option<Hit> {
        self.closest_hit_filtered_tallied(ray, &mut (), accept)
    }

    /// [`Self::closest_hit_filtered`] reporting its work to `tally`, as
    /// [`Self::closest_hit_tallied`] does.
    pub fn closest_hit_filtered_tallied<T: Tally>(
        &self,
        ray: &Ray,
        tally: &mut T,
        mut accept: impl FnMut(u32, f32, f32) -> bool,
    ) -> Option<Hit> {
        let wray = WatertightRay::new(ray);
        let mut best: Option<Hit> = None;
        self.nodes.traverse_tallied::<false, T>(
            ray,
            self.kernel,
            tally,
            |first, count, t_max, tally| {
                let mut found = false;
                for gi in first as usize..(first + count) as usize {
                    let (g, ids) = (&self.groups[gi], &self.group_prims[gi]);
                    let lanes = real_lanes(ids);
                    tally.prims(lanes as u32);
                    for (lane, &prim) in ids.iter().enumerate().take(lanes) {
                        let [v0, v1, v2] = g.triangle(lane);
                        if let Some(h) = intersect_triangle(&wray, *t_max, v0, v1, v2)
                            && accept(prim, h.b1, h.b2)
                        {
                            *t_max = h.t;
                            best = Some(self.hit_from(gi, lane, h.t, h.b1, h.b2));
                            found = true;
                        }
                    }
                }
                found
            },
        );
        best
    }

    /// Whether some hit has `accept(prim, b1, b2)` true (see [`Self::closest_hit_filtered`]);
    /// stops at the first one.
    pub fn any_hit_filtered(
        &self,
        ray: &Ray,
        mut accept: impl FnMut(u32, f32, f32) -> bool,
    ) -> bool {
        let wray = WatertightRay::new(ray);
        self.nodes
            .traverse::<true>(ray, self.kernel, |first, count, t_max| {
                (first as usize..(first + count) as usize).any(|gi| {
                    let (g, ids) = (&self.groups[gi], &self.group_prims[gi]);
                    (0..real_lanes(ids)).any(|lane| {
                        let [v0, v1, v2] = g.triangle(lane);
                        intersect_triangle(&wray, *t_max, v0, v1, v2)
                            .is_some_and(|h| accept(ids[lane], h.b1, h.b2))
                    })
                })
            })
    }
}

/// Rays per packet of [`TriangleBvh8::closest_hit_packet`] and [`TriangleBvh8::any_hit_packet`].
pub const PACKET: usize = 16;

/// 16-ray packets (`packet8.rs`): for coherent rays (neighbouring primary rays, shadow
/// rays toward one light). Hits are those of the one-ray queries, `t` bit for bit (the same
/// triangle too, unless two are hit at exactly the same `t`). Rays that interval bounds do
/// not suit (going another way along an axis than most of the packet, a zero direction
/// component), packets with fewer than eight rays of one octant, closest-hit packets with
/// any ray of another octant, partial packets and CPUs without AVX2 are traced one ray at a
/// time; so are, from where the packet
/// stopped, packets found incoherent during traversal (too few rays per leaf reached).
impl TriangleBvh8 {
    /// The closest hit of each of `rays` (at most [`PACKET`]) into `hits` (as many).
    pub fn closest_hit_packet(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert!(rays.len() <= PACKET && hits.len() == rays.len());
        #[cfg(target_arch = "x86_64")]
        if let Ok(full) = <&[Ray; PACKET]>::try_from(rays)
            && self.kernel == Kernel::Avx2
            && self.nodes.stack_need < crate::kernel8::STACK
        {
            let mut found = [None; PACKET];
            // SAFETY: `Kernel::Avx2` is only stored when the CPU has AVX2.
            let left = unsafe {
                crate::packet8::closest(&self.nodes.nodes, &self.groups, full, &mut found)
            };
            // `found` by reference: by value, the loop copied its 384 bytes first.
            for (i, ((h, f), ray)) in hits.iter_mut().zip(&found).zip(rays).enumerate() {
                let packet_hit = f.map(|(g, lane, t, b1, b2)| {
                    self.hit_from(g as usize, lane as usize, t, b1, b2)
                });
                *h = if left >> i & 1 == 0 {
                    packet_hit
                } else {
                    // Finished alone, from the packet's closest hit so far: a one-ray query
                    // to it (`t_max` is exclusive) finds only nearer hits.
                    let mut rest = *ray;
                    if let Some(found) = packet_hit {
                        rest.t_max = found.t;
                    }
                    self.closest_hit(&rest).or(packet_hit)
                };
            }
            return;
        }
        for (h, r) in hits.iter_mut().zip(rays) {
            *h = self.closest_hit(r);
        }
    }

    /// Whether each of `rays` (at most [`PACKET`]) hits anything: bit `i` for ray `i`.
    pub fn any_hit_packet(&self, rays: &[Ray]) -> u32 {
        assert!(rays.len() <= PACKET);
        #[cfg(target_arch = "x86_64")]
        if let Ok(full) = <&[Ray; PACKET]>::try_from(rays)
            && self.kernel == Kernel::Avx2
            && self.nodes.stack_need < crate::kernel8::STACK
        {
            // SAFETY: as above.
            let (occluded, left) =
                unsafe { crate::packet8::any(&self.nodes.nodes, &self.groups, full) };
            return occluded
                | rays
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| left >> i & 1 == 1)
                    .map(|(i, r)| u32::from(self.any_hit(r)) << i)
                    .sum::<u32>();
        }
        rays.iter()
            .enumerate()
            .map(|(i, r)| u32::from(self.any_hit(r)) << i)
            .sum()
    }
}

impl RayQuery for TriangleBvh8 {
    #[inline]
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if self.kernel == Kernel::Avx2 {
            // SAFETY: `Kernel::Avx2` is only stored when the CPU has AVX2 (`or_supported`,
            // `detect`), `fma` only when it has FMA3 too.
            return unsafe {
                if self.fma {
                    self.closest_avx2_fma(ray)
                } else {
                    self.closest_avx2(ray)
                }
            };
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
            return unsafe {
                if self.fma {
                    self.any_avx2_fma(ray)
                } else {
                    self.any_avx2(ray)
                }
            };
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

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::brute_force_closest;

    /// The flat-stack kernel ([`crate::kernel8`]) answers exactly as the generic AVX2 traversal
    /// (same triangle, same `t`, `b1`, `b2` bits: the visiting order is the same) and as brute
    /// force, on soups with tiny, huge and axis-aligned triangles and rays with zero direction
    /// components and finite ends; so does its FMA form where the CPU has FMA3.
    #[test]
    fn flat_stack_kernel_equals_the_generic_traversal_and_brute_force() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut f = crate::test_rng::unit_floats(0x9E37_79B9_7F4A_7C15u64);
        for case in 0..24usize {
            let n = 1 + case * case * 7;
            let mut tris: Vec<Triangle> = Vec::with_capacity(n);
            for i in 0..n {
                let c = Vec3::new(f(), f(), f()) * 4.0 - 2.0;
                let size = [0.3, 1e-4, 3.0][i % 3];
                let mut e = || (Vec3::new(f(), f(), f()) - 0.5) * size;
                let (mut a, mut b) = (e(), e());
                if i % 5 == 0 {
                    // Axis-aligned: flat in z.
                    a.z = 0.0;
                    b.z = 0.0;
                }
                tris.push([c, c + a, c + b]);
            }
            let bvh = TriangleBvh8::new(&tris, &TriangleBvh8::params()).unwrap();
            assert!(bvh.nodes.stack_need < crate::kernel8::STACK);
            for r in 0..300 {
                let o = Vec3::new(f(), f(), f()) * 8.0 - 4.0;
                let target = tris[r % tris.len()][0] + (Vec3::new(f(), f(), f()) - 0.5) * 0.2;
                let mut d = target - o;
                if r % 7 == 0 {
                    d.x = 0.0;
                }
                if r % 11 == 0 {
                    d.y = -0.0;
                }
                if d == Vec3::ZERO {
                    d = Vec3::Z;
                }
                let t_max = if r % 3 == 0 { f() * 2.0 } else { f32::INFINITY };
                let ray = Ray::segment(o, d, t_max);
                // SAFETY: AVX2 was detected above.
                let (fast, generic, fast_any, generic_any) = unsafe {
                    (
                        bvh.closest_avx2(&ray),
                        bvh.closest_avx2_generic(&ray),
                        bvh.any_avx2(&ray),
                        bvh.any_avx2_generic(&ray),
                    )
                };
                let bits = |h: Option<Hit>| h.map(|h| (h.prim, h.t.to_bits(), h.b1, h.b2));
                assert_eq!(bits(fast), bits(generic), "case {case} ray {r}");
                let want = brute_force_closest(&tris, &ray);
                assert_eq!(
                    fast.map(|h| h.t.to_bits()),
                    want.map(|h| h.t.to_bits()),
                    "case {case} ray {r}"
                );
                assert_eq!(fast_any, want.is_some());
                assert_eq!(generic_any, fast_any);
                if crate::kernel8::fma_detected() {
                    // SAFETY: AVX2 and FMA were detected.
                    let (fma, fma_any) =
                        unsafe { (bvh.closest_avx2_fma(&ray), bvh.any_avx2_fma(&ray)) };
                    // The same t; the same triangle but at exact ties (none in these soups).
                    assert_eq!(bits(fma), bits(fast), "fma: case {case} ray {r}");
                    assert_eq!(fma_any, fast_any, "fma: case {case} ray {r}");
                }
            }
        }
    }

    /// After spatial splits, `validate` finds a leaf box shrunk off part of its triangles.
    #[test]
    fn validate_finds_an_uncovered_triangle_after_spatial_splits() {
        // Diagonal planks: their boxes are large squares around thin strips.
        let (d, w) = (Vec3::new(1.0, 1.0, 0.0), Vec3::new(1.0, -1.0, 0.0));
        let tris: Vec<Triangle> = (0..40)
            .map(|i| {
                let o = (i as f32 * 0.2 - 4.0) * w;
                [o - 10.0 * d, o + 10.0 * d, o + 10.0 * d + 0.1 * w]
            })
            .collect();
        let params = BuildParams {
            quality: crate::BuildQuality::High,
            ..TriangleBvh8::params()
        };
        let bvh = TriangleBvh8::new(&tris, &params).unwrap();
        bvh.validate(&tris).unwrap();
        assert!(bvh.reference_count() > tris.len());
        let (node, lane) = bvh
            .nodes()
            .iter()
            .enumerate()
            .find_map(|(i, n)| {
                (0..8)
                    .find(|&l| {
                        n.children[l] != crate::wide::EMPTY_LANE
                            && n.children[l] & crate::wide::LEAF_BIT != 0
                    })
                    .map(|l| (i, l))
            })
            .unwrap();
        let mut broken = bvh.clone();
        let b = broken.nodes.nodes[node].lane_bounds(lane);
        let shrunk = Aabb::new(b.min, b.min + 1e-3 * (b.max - b.min));
        broken.nodes.nodes[node].set_lane_bounds(lane, shrunk);
        assert!(matches!(
            broken.validate(&tris),
            Err(ValidateError::TriangleNotCovered { .. }
                | ValidateError::PrimitiveNotContained { .. })
        ));
    }
}
