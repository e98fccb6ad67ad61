//! The binary BVH (BVH2) over primitives given as boxes, with closure-based traversal.
//!
//! ## Node layout (32 bytes, [`BvhNode`])
//!
//! | bytes  | field           | meaning                                                      |
//! |--------|-----------------|--------------------------------------------------------------|
//! | 0..12  | `min: [f32; 3]` | lower corner of the node's box                               |
//! | 12..16 | `left_or_first` | inner: index of the left child (the right one follows it); leaf: first entry in the primitive index array |
//! | 16..28 | `max: [f32; 3]` | upper corner                                                 |
//! | 28..32 | `count`         | 0 for an inner node; the number of primitives of a leaf     |
//!
//! Node 0 is the root. Nodes are stored depth first with siblings adjacent, so every child has
//! a larger index than its parent (refit walks the array backwards). A leaf covers
//! `prim_indices[first .. first + count]`, which hold the caller's primitive indices. The tree
//! over zero primitives is a single leaf with `count = 0` and an empty box.

use prism_math::{Aabb, Ray, Vec3};

use crate::build::{self, BuildError, BuildParams};
use crate::raybox::{INLINE_STACK, InlineStack, ROBUST_FAR, RayBox, Stack, VecStack};
use crate::tally::Tally;
use crate::triangle_bvh::{Triangle, triangle_bounds};
use crate::validate::{self, ValidateError};

/// A BVH2 node; see the [module docs](self) for the layout.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct BvhNode {
    /// Lower corner of the box.
    pub min: [f32; 3],
    /// Inner node: index of the left child (the right child is `left_or_first + 1`).
    /// Leaf: index of the first entry of the leaf's range in [`Bvh::prim_indices`].
    pub left_or_first: u32,
    /// Upper corner of the box.
    pub max: [f32; 3],
    /// 0 for an inner node, otherwise the number of primitives in the leaf.
    pub count: u32,
}

const _: () = assert!(size_of::<BvhNode>() == 32);

impl BvhNode {
    /// A placeholder: the builder reserves a pair of children with it and fills it in later.
    pub(crate) const UNUSED: BvhNode = BvhNode {
        min: [0.0; 3],
        left_or_first: u32::MAX,
        max: [0.0; 3],
        count: u32::MAX,
    };

    pub(crate) fn leaf(b: Aabb, first: u32, count: u32) -> Self {
        Self {
            min: b.min.to_array(),
            left_or_first: first,
            max: b.max.to_array(),
            count,
        }
    }

    pub(crate) fn inner(b: Aabb, left: u32) -> Self {
        Self {
            min: b.min.to_array(),
            left_or_first: left,
            max: b.max.to_array(),
            count: 0,
        }
    }

    /// True for a leaf (including the empty root of a tree over no primitives).
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.count > 0 || self.left_or_first == 0
    }

    /// The node's box.
    pub fn bounds(&self) -> Aabb {
        Aabb::new(Vec3::from_array(self.min), Vec3::from_array(self.max))
    }

    pub(crate) fn set_bounds(&mut self, b: Aabb) {
        self.min = b.min.to_array();
        self.max = b.max.to_array();
    }
}

/// A binary BVH over primitives known by their boxes: a BLAS over triangles or a TLAS over
/// instances and analytic shapes alike. Queries take a closure that intersects one primitive.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<BvhNode>,
    prim_indices: Vec<u32>,
    depth: u32,
}

impl Bvh {
    /// Builds over `prim_bounds` (primitive `i` has box `prim_bounds[i]`) with the binned SAH
    /// ([`crate::build`]). Empty boxes are allowed (such primitives are never tested); boxes
    /// with NaN corners count as empty. The result depends only on the input, not on the
    /// number of rayon threads.
    pub fn build(prim_bounds: &[Aabb], params: &BuildParams) -> Result<Self, BuildError> {
        build::check(params, prim_bounds.len())?;
        build::binary_only(params)?;
        Ok(Self::from_built(build::build(prim_bounds, params)))
    }

    /// [`Bvh::build`] over the boxes of `triangles` (`triangle_bounds`), computed straight
    /// into the builder's working array (no intermediate array of boxes).
    pub(crate) fn build_triangles(
        triangles: &[Triangle],
        params: &BuildParams,
    ) -> Result<Self, BuildError> {
        build::check(params, triangles.len())?;
        build::binary_only(params)?;
        let refs = build::boxes_of(triangles, triangle_bounds);
        Ok(Self::from_built(build::build_boxes(refs, params)))
    }

    /// The tree of a build; with spatial splits ([`crate::sbvh`]) a primitive may appear in
    /// several leaves, and node boxes bound the parts of primitives below them.
    pub(crate) fn from_built(built: build::Built) -> Self {
        Self {
            nodes: built.nodes,
            prim_indices: built.prims,
            depth: built.depth,
        }
    }

    /// The nodes, root first (layout in the [module docs](self)).
    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }

    /// The primitive index array the leaves point into: a permutation of `0..len`.
    pub fn prim_indices(&self) -> &[u32] {
        &self.prim_indices
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.prim_indices.len()
    }

    /// True when the tree holds no primitive.
    pub fn is_empty(&self) -> bool {
        self.prim_indices.is_empty()
    }

    /// Levels below the root (0 when the root is a leaf).
    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// The box of everything in the tree.
    pub fn bounds(&self) -> Aabb {
        self.nodes[0].bounds()
    }

    /// The SAH cost of the tree (MacDonald & Booth 1990) with unit costs: the expected number
    /// of node visits plus primitive tests of a random ray that hits the root box, summed in
    /// `f64`. A quality measure for comparing builds.
    pub fn sah_cost(&self) -> f64 {
        let root = self.nodes[0].bounds().surface_area() as f64;
        if root <= 0.0 {
            return 0.0;
        }
        self.nodes
            .iter()
            .map(|n| {
                let a = n.bounds().surface_area() as f64 / root;
                if n.is_leaf() { a * n.count as f64 } else { a }
            })
            .sum()
    }

    /// Updates every node's box from new primitive boxes, keeping the topology (for moving
    /// geometry; the tree's quality degrades as the primitives move away from where it was
    /// built). `prim_bounds` must have as many boxes as the tree was built over.
    pub fn refit(&mut self, prim_bounds: &[Aabb]) -> Result<(), BuildError> {
        if prim_bounds.len() != self.len() {
            return Err(BuildError::PrimitiveCountChanged {
                expected: self.len(),
                found: prim_bounds.len(),
            });
        }
        self.refit_with(|p| prim_bounds[p as usize]);
        Ok(())
    }

    /// Refit with the box of primitive `p` given by `bounds(p)`.
    pub(crate) fn refit_with(&mut self, bounds: impl Fn(u32) -> Aabb) {
        for i in (0..self.nodes.len()).rev() {
            let n = self.nodes[i];
            let b = if n.is_leaf() {
                let range = n.left_or_first as usize..(n.left_or_first + n.count) as usize;
                self.prim_indices[range]
                    .iter()
                    .fold(Aabb::EMPTY, |b, &p| b.union(bounds(p)))
            } else {
                let l = n.left_or_first as usize;
                self.nodes[l].bounds().union(self.nodes[l + 1].bounds())
            };
            self.nodes[i].set_bounds(b);
        }
    }

    /// Checks every invariant of the tree against the primitive boxes it should bound: see
    /// [`ValidateError`] for the list. Returns the first violation found.
    pub fn validate(&self, prim_bounds: &[Aabb]) -> Result<(), ValidateError> {
        validate::validate_bvh2(&self.nodes, &self.prim_indices, prim_bounds.len(), |p| {
            prim_bounds[p as usize]
        })
    }

    /// The closest primitive along `ray`: calls `intersect(prim, ray)` for candidate
    /// primitives, near subtrees first, where `ray.t_max` is the closest distance found so far
    /// (the closure should return hits with `0 < t < ray.t_max` only). Returns the primitive
    /// and distance of the closest hit. Boxes are tested conservatively (the slab test's far
    /// distance is widened by 16 ulps, beyond Ize 2013's `1 + 2γ₃`), so no primitive the ray
    /// hits before the closest hit is skipped.
    ///
    /// A closure that finds more than a distance (a TLAS whose primitives are instances of a
    /// mesh BVH, say) keeps it in a captured variable: a value it returns is accepted exactly
    /// when it is below `ray.t_max`, so the last one it returned is the winner's.
    ///
    /// ```
    /// use prism_bvh::{BuildParams, Bvh, RayQuery, TriangleBvh};
    /// use prism_math::{Aabb, Ray, Vec3};
    ///
    /// // One mesh (a BLAS), used by two instances that translate it.
    /// let tri = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
    /// let blas = TriangleBvh::new(&[tri], &BuildParams::default()).unwrap();
    /// let offsets = [Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 0.0, -3.0)];
    /// let bounds: Vec<Aabb> = offsets.iter().map(|&o| Aabb::new(o, o + Vec3::new(1.0, 1.0, 0.0))).collect();
    /// let tlas = Bvh::build(&bounds, &BuildParams::default()).unwrap();
    ///
    /// let ray = Ray::new(Vec3::new(0.25, 0.25, 5.0), -Vec3::Z);
    /// let mut hit = None;
    /// let found = tlas.closest_hit(&ray, |inst, r| {
    ///     let local = Ray::segment(r.origin - offsets[inst as usize], r.dir, r.t_max);
    ///     let h = blas.closest_hit(&local)?;
    ///     hit = Some((inst, h));
    ///     Some(h.t)
    /// });
    /// assert_eq!(found.map(|f| f.0), Some(0));
    /// assert_eq!(hit.map(|(inst, h)| (inst, h.prim)), Some((0, 0)));
    /// ```
    pub fn closest_hit(
        &self,
        ray: &Ray,
        mut intersect: impl FnMut(u32, &Ray) -> Option<f32>,
    ) -> Option<(u32, f32)> {
        self.closest_hit_tallied(ray, &mut (), |p, r, _| intersect(p, r))
    }

    /// [`Bvh::closest_hit`] counting the nodes it visits into `tally` (see [`crate::tally`]);
    /// `intersect` receives the tally too, to count what it tests (primitives, or the nodes
    /// of a BLAS below).
    pub fn closest_hit_tallied<T: Tally>(
        &self,
        ray: &Ray,
        tally: &mut T,
        mut intersect: impl FnMut(u32, &Ray, &mut T) -> Option<f32>,
    ) -> Option<(u32, f32)> {
        let mut r = *ray;
        let mut best = None;
        self.traverse_tallied::<false, T>(ray, ray.t_max, tally, |first, count, t_max, tally| {
            let mut hit = false;
            for &p in &self.prim_indices[first as usize..(first + count) as usize] {
                r.t_max = *t_max;
                if let Some(t) = intersect(p, &r, tally)
                    && t < *t_max
                {
                    *t_max = t;
                    best = Some((p, t));
                    hit = true;
                }
            }
            hit
        });
        best
    }

    /// True when `occluded(prim, ray)` is true for some primitive; stops at the first one
    /// (shadow rays). Subtrees are visited in no particular order.
    pub fn any_hit(&self, ray: &Ray, mut occluded: impl FnMut(u32, &Ray) -> bool) -> bool {
        self.traverse::<true>(ray, ray.t_max, |first, count, _| {
            self.prim_indices[first as usize..(first + count) as usize]
                .iter()
                .any(|&p| occluded(p, ray))
        })
    }

    /// Visits the leaves the ray reaches: `leaf(first, count, &mut t_max)` returns true when it
    /// found a hit (and then lowered `t_max`, for a closest-hit query). With `ANY`, returns
    /// true at the first hit.
    #[inline]
    pub(crate) fn traverse<const ANY: bool>(
        &self,
        ray: &Ray,
        t_max: f32,
        mut leaf: impl FnMut(u32, u32, &mut f32) -> bool,
    ) -> bool {
        self.traverse_tallied::<ANY, ()>(ray, t_max, &mut (), |first, count, t_max, _| {
            leaf(first, count, t_max)
        })
    }

    /// [`Bvh::traverse`] reporting each node visit to `tally` (see [`crate::tally`]), which
    /// the leaf callback also receives.
    #[inline]
    pub(crate) fn traverse_tallied<const ANY: bool, T: Tally>(
        &self,
        ray: &Ray,
        t_max: f32,
        tally: &mut T,
        leaf: impl FnMut(u32, u32, &mut f32, &mut T) -> bool,
    ) -> bool {
        let rb = RayBox::new(ray);
        if self.depth as usize <= INLINE_STACK {
            let stack = &mut InlineStack::<INLINE_STACK>::new();
            self.traverse_with::<ANY, _, T>(&rb, t_max, leaf, stack, tally)
        } else {
            self.traverse_with::<ANY, _, T>(&rb, t_max, leaf, &mut VecStack(Vec::new()), tally)
        }
    }

    #[inline]
    fn traverse_with<const ANY: bool, S: Stack, T: Tally>(
        &self,
        rb: &RayBox,
        mut t_max: f32,
        mut leaf: impl FnMut(u32, u32, &mut f32, &mut T) -> bool,
        stack: &mut S,
        tally: &mut T,
    ) -> bool {
        let nodes = &self.nodes[..];
        let root = &nodes[0];
        if rb.hit_box(&root.min, &root.max, t_max).is_none() {
            tally.node();
            return false;
        }
        let mut found = false;
        let mut cur = 0u32;
        loop {
            let node = &nodes[cur as usize];
            tally.node();
            if node.is_leaf() {
                if node.count > 0 && leaf(node.left_or_first, node.count, &mut t_max, tally) {
                    found = true;
                    if ANY {
                        return true;
                    }
                }
            } else {
                let l = node.left_or_first;
                let (a, b) = (&nodes[l as usize], &nodes[l as usize + 1]);
                let ta = rb.hit_box(&a.min, &a.max, t_max);
                let tb = rb.hit_box(&b.min, &b.max, t_max);
                match (ta, tb) {
                    (Some(ta), Some(tb)) => {
                        let (near, far, tf) = if ta <= tb {
                            (l, l + 1, tb)
                        } else {
                            (l + 1, l, ta)
                        };
                        stack.push((far, tf));
                        cur = near;
                        continue;
                    }
                    (Some(_), None) => {
                        cur = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        cur = l + 1;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop the next subtree that may still hold a closer hit.
            loop {
                let Some((n, t)) = stack.pop() else {
                    return found;
                };
                if ANY || t <= t_max * ROBUST_FAR {
                    cur = n;
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxes(n: usize) -> Vec<Aabb> {
        (0..n)
            .map(|i| {
                let x = (i * 7919 % 1000) as f32 * 0.01;
                let y = (i * 104729 % 997) as f32 * 0.01;
                Aabb::new(Vec3::new(x, y, 0.0), Vec3::new(x + 0.05, y + 0.05, 0.05))
            })
            .collect()
    }

    #[test]
    fn node_is_32_bytes_and_trees_validate() {
        assert_eq!(size_of::<BvhNode>(), 32);
        for n in [0, 1, 2, 3, 17, 1000] {
            let b = boxes(n);
            let bvh = Bvh::build(&b, &BuildParams::default()).unwrap();
            bvh.validate(&b).unwrap();
            assert_eq!(bvh.len(), n);
        }
    }

    #[test]
    fn closest_hit_finds_the_nearest_box_with_a_box_closure() {
        let b = boxes(500);
        let bvh = Bvh::build(&b, &BuildParams::default()).unwrap();
        let ray = Ray::new(
            Vec3::new(3.0, 4.0, 10.0),
            Vec3::new(0.01, -0.02, -1.0).normalize(),
        );
        let rb = RayBox::new(&ray);
        let hit_box = |p: u32, r: &Ray| {
            rb.hit_box(
                &b[p as usize].min.to_array(),
                &b[p as usize].max.to_array(),
                r.t_max,
            )
            .filter(|&t| t < r.t_max)
        };
        let brute = (0..b.len() as u32)
            .filter_map(|p| hit_box(p, &ray).map(|t| (p, t)))
            .min_by(|x, y| x.1.total_cmp(&y.1));
        assert_eq!(
            bvh.closest_hit(&ray, hit_box).map(|h| h.1),
            brute.map(|h| h.1)
        );
        assert_eq!(
            bvh.any_hit(&ray, |p, r| hit_box(p, r).is_some()),
            brute.is_some()
        );
    }
}
