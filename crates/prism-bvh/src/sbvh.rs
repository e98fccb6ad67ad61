//! The split BVH builder ([`crate::BuildQuality::High`]): binned SAH with spatial splits.
//!
//! Stich, Friedrich & Dietrich, "Spatial Splits in Bounding Volume Hierarchies", High
//! Performance Graphics 2009. An object split (the binned SAH of [`crate::build`]) puts each
//! triangle on one side, and long or unevenly sized triangles leave the two children
//! overlapping. A spatial split cuts space instead: a triangle that straddles the plane goes to
//! both children, each *reference* with the box of its part of the triangle (the triangle
//! clipped to the plane and to the reference's own box). Per node:
//!
//! 1. the best object split, as the fast builder finds it;
//! 2. where its children's boxes overlap by more than [`OVERLAP_ALPHA`] of the root's surface
//!    area (Stich et al.'s α; or where no object split exists), the best spatial split:
//!    [`SPATIAL_BINS`] equal slabs of the node's box along each axis, each reference's
//!    triangle clipped into every slab it spans, entry and exit counts per slab, the SAH swept
//!    over the slab boundaries;
//! 3. the cheaper of the two, if cheaper than a leaf (the cost model of [`crate::build`]);
//! 4. for a spatial split, the straddling references are clipped exactly: the triangle cut at
//!    the plane, each side's box bounding its part ([`split_box`]); and *reference
//!    unsplitting*: a straddling reference goes to one side whole when that costs less than
//!    the duplicate (their `C_1`, `C_2` against `C_split`).
//!
//! A spatial split is taken only when both children hold references and the duplicates fit
//! the node's share of the budget (which, with `max_sah_depth`, ends the recursion): at most
//! [`MAX_DUPLICATES`] extra references per triangle in all, handed down to the children in
//! proportion to their reference counts (an integer rule, so the tree does not depend on
//! which subtrees rayon builds in parallel, nor on the thread count).

use prism_math::Vec3A;

use crate::build::{Box3, BuildParams, Builder, Built, MAX_PRIMITIVES, bounds_of};
use crate::bvh::BvhNode;
use crate::triangle_bvh::Triangle;

/// Spatial splits are tried where the best object split's children overlap by more than this
/// fraction of the root's surface area (Stich et al. 2009 recommend 10⁻⁵).
pub const OVERLAP_ALPHA: f32 = 1e-5;
/// Slabs per axis of the spatial-split search; nodes of at most [`SMALL_NODE`] references use
/// half as many (their triangles span many slabs, and each slab spanned is one clipping: at
/// 16 slabs, clipping in small nodes was most of the build's time on the bunny).
pub const SPATIAL_BINS: usize = 16;
/// See [`SPATIAL_BINS`].
pub const SMALL_NODE: usize = 32;
/// The most extra references per triangle (the split budget): at most twice as many
/// references as triangles.
pub const MAX_DUPLICATES: f64 = 1.0;

/// References of a node: the box of each one's part of its triangle, and the triangle.
struct Refs {
    boxes: Vec<Box3>,
    prims: Vec<u32>,
}

impl Refs {
    fn with_capacity(n: usize) -> Self {
        Self {
            boxes: Vec::with_capacity(n),
            prims: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, b: Box3, p: u32) {
        self.boxes.push(b);
        self.prims.push(p);
    }

    fn len(&self) -> usize {
        self.prims.len()
    }
}

/// The tree as built, before it is laid out.
enum Tmp {
    Leaf { bounds: Box3, prims: Vec<u32> },
    Inner { bounds: Box3, kids: Box<(Tmp, Tmp)> },
}

/// A spatial split: the plane `x[axis] = pos`, with the binned estimate of both sides.
struct Spatial {
    axis: usize,
    pos: f32,
    cost: f32,
    left: Box3,
    right: Box3,
    nl: u32,
    nr: u32,
}

#[inline]
fn is_empty(b: &Box3) -> bool {
    b.min.cmpgt(b.max).any()
}

#[inline]
fn intersect(a: Box3, b: Box3) -> Box3 {
    Box3 {
        min: a.min.max(b.min),
        max: a.max.min(b.max),
    }
}

/// The boxes of the parts of triangle `tri` inside `b` on either side of the plane
/// `x[axis] = pos` (empty where there is none). Each side's box bounds the vertices on that
/// side and the points where edges cross the plane, cut to `b` and to the half-space. The
/// crossing points are computed in floating point, so their other two coordinates are widened
/// by a few ulps (2⁻²⁰ of the edge's magnitude): the boxes stay conservative, and a ray that
/// hits the triangle near the plane enters one of them.
pub(crate) fn split_box(tri: &[Vec3A; 3], b: Box3, axis: usize, pos: f32) -> (Box3, Box3) {
    // One copy per axis, so that `v[axis]` is a lane extract rather than a trip through memory
    // (clipping is most of the build's time).
    match axis {
        0 => split_box_on::<0>(tri, b, pos),
        1 => split_box_on::<1>(tri, b, pos),
        _ => split_box_on::<2>(tri, b, pos),
    }
}

/// [`split_box`] along `AXIS`.
#[inline(always)]
fn split_box_on<const AXIS: usize>(tri: &[Vec3A; 3], b: Box3, pos: f32) -> (Box3, Box3) {
    let axis = AXIS;
    let (mut l, mut r) = (Box3::EMPTY, Box3::EMPTY);
    for e in 0..3 {
        let (v0, v1) = (tri[e], tri[(e + 1) % 3]);
        let (a0, a1) = (v0[axis], v1[axis]);
        if a0 <= pos {
            l = l.grow(v0);
        }
        if a0 >= pos {
            r = r.grow(v0);
        }
        if (a0 < pos && a1 > pos) || (a0 > pos && a1 < pos) {
            let t = ((pos - a0) / (a1 - a0)).clamp(0.0, 1.0);
            let mut p = v0 + t * (v1 - v0);
            let mut eps = (v0.abs() + v1.abs()) * (1.0 / (1 << 20) as f32);
            p[axis] = pos;
            eps[axis] = 0.0;
            let cross = Box3 {
                min: p - eps,
                max: p + eps,
            };
            l = l.union(cross);
            r = r.union(cross);
        }
    }
    let mut l = intersect(l, b);
    let mut r = intersect(r, b);
    l.max[axis] = l.max[axis].min(pos);
    r.min[axis] = r.min[axis].max(pos);
    let empty = |x: Box3| if is_empty(&x) { Box3::EMPTY } else { x };
    (empty(l), empty(r))
}

/// Builds over `tris` with spatial splits. `params` must have passed [`crate::build::check`].
pub(crate) fn build(tris: &[Triangle], params: &BuildParams) -> Built {
    let n = tris.len();
    if n == 0 {
        return Built {
            nodes: vec![BvhNode::leaf(prism_math::Aabb::EMPTY, 0, 0)],
            prims: Vec::new(),
            depth: 0,
        };
    }
    let mut refs = Refs::with_capacity(n);
    for (i, t) in tris.iter().enumerate() {
        let b = crate::triangle_bvh::triangle_bounds(t);
        // As in the fast build, a box with a NaN corner is empty: it can hold no hit.
        let b = if b.min.is_nan() || b.max.is_nan() {
            Box3::EMPTY
        } else {
            Box3 {
                min: b.min.into(),
                max: b.max.into(),
            }
        };
        refs.push(b, i as u32);
    }
    let (bounds, centroids) = bounds_of(&refs.boxes);
    let s = Sbvh {
        b: Builder::new(params),
        tris,
        min_overlap: OVERLAP_ALPHA * bounds.half_area(),
    };
    let budget = ((n as f64 * MAX_DUPLICATES) as usize).min(MAX_PRIMITIVES - n);
    let tree = s.node(refs, bounds, centroids, 0, budget);
    layout(&tree)
}

struct Sbvh<'a> {
    b: Builder,
    tris: &'a [Triangle],
    /// `OVERLAP_ALPHA` times the root's half area.
    min_overlap: f32,
}

impl Sbvh<'_> {
    fn tri(&self, p: u32) -> [Vec3A; 3] {
        self.tris[p as usize].map(Vec3A::from)
    }

    /// The subtree over `r` (box `bounds`, centroid box `centroids`) with at most `budget`
    /// duplicated references.
    fn node(&self, mut r: Refs, bounds: Box3, centroids: Box3, depth: u32, budget: usize) -> Tmp {
        let n = r.len();
        let p = &self.b.params;
        let must_split = n as u32 > p.max_leaf_size;
        // As in the fast build: no split of one leaf block can be cheaper than the leaf.
        let never_cheaper = n as u32 <= p.leaf_block && p.traversal_cost >= p.intersection_cost;
        if n == 1 || (never_cheaper && !must_split) {
            return Tmp::Leaf {
                bounds,
                prims: r.prims,
            };
        }
        let sah = depth < p.max_sah_depth;
        let area = bounds.half_area();
        let leaf_cost = p.intersection_cost * area * self.b.blocks(n as u32);
        let worth = |cost: f32| {
            must_split || p.traversal_cost * area + p.intersection_cost * cost < leaf_cost
        };
        let object = if sah {
            self.b.find_split(&r.boxes, centroids)
        } else {
            None
        };
        let try_spatial = sah
            && budget > 0
            && object
                .as_ref()
                .is_none_or(|(s, _)| intersect(s.left, s.right).half_area() > self.min_overlap);
        let spatial = if try_spatial {
            self.find_spatial(&r, bounds)
        } else {
            None
        };
        let spatial_first = match (&object, &spatial) {
            (_, None) => false,
            (None, Some(_)) => true,
            (Some((o, _)), Some(s)) => s.cost < o.cost,
        };
        let mut children = None;
        if spatial_first && let Some(s) = spatial.as_ref().filter(|s| worth(s.cost)) {
            children = self.split_spatial(&r, s, budget);
        }
        let (l, rr, duplicates) = match children {
            Some((l, rr)) => {
                let d = l.len() + rr.len() - n;
                (l, rr, d)
            }
            None => {
                let nl = match &object {
                    Some((s, frame)) if worth(s.cost) => {
                        self.b.partition(&mut r.boxes, &mut r.prims, s, frame).0
                    }
                    // No plane separates the centroids, or the depth limit is reached.
                    _ if must_split => n / 2,
                    _ => {
                        return Tmp::Leaf {
                            bounds,
                            prims: r.prims,
                        };
                    }
                };
                let right = Refs {
                    boxes: r.boxes.split_off(nl),
                    prims: r.prims.split_off(nl),
                };
                (r, right, 0)
            }
        };
        let rest = budget - duplicates;
        let left_budget = (rest as u64 * l.len() as u64 / (l.len() + rr.len()) as u64) as usize;
        let right_budget = rest - left_budget;
        let parallel = l.len().min(rr.len()) >= p.parallel_threshold;
        let build = |refs: Refs, budget: usize| {
            let (b, c) = bounds_of(&refs.boxes);
            self.node(refs, b, c, depth + 1, budget)
        };
        let (a, b) = if parallel {
            rayon::join(|| build(l, left_budget), || build(rr, right_budget))
        } else {
            (build(l, left_budget), build(rr, right_budget))
        };
        Tmp::Inner {
            bounds,
            kids: Box::new((a, b)),
        }
    }

    /// The cheapest spatial split of `r` (whose box is `bounds`), if one has references on
    /// both sides.
    fn find_spatial(&self, r: &Refs, bounds: Box3) -> Option<Spatial> {
        if r.len() <= SMALL_NODE {
            self.find_spatial_k::<{ SPATIAL_BINS / 2 }>(r, bounds)
        } else {
            self.find_spatial_k::<SPATIAL_BINS>(r, bounds)
        }
    }

    /// [`Self::find_spatial`] over `K` slabs per axis.
    fn find_spatial_k<const K: usize>(&self, r: &Refs, bounds: Box3) -> Option<Spatial> {
        let mut best: Option<Spatial> = None;
        for axis in 0..3 {
            let lo = bounds.min[axis];
            let extent = bounds.max[axis] - lo;
            let scale = K as f32 / extent;
            if !(extent > 0.0 && scale.is_finite()) {
                continue;
            }
            let plane = |i: usize| lo + i as f32 * (extent / K as f32);
            let bin = |x: f32| (((x - lo) * scale) as usize).min(K - 1);
            let mut boxes = [Box3::EMPTY; K];
            let mut entries = [0u32; K];
            let mut exits = [0u32; K];
            for (&b, &p) in r.boxes.iter().zip(&r.prims) {
                if is_empty(&b) {
                    entries[0] += 1;
                    exits[0] += 1;
                    continue;
                }
                let (first, last) = (bin(b.min[axis]), bin(b.max[axis]));
                entries[first] += 1;
                exits[last] += 1;
                if first == last {
                    boxes[first] = boxes[first].union(b);
                    continue;
                }
                // The triangle clipped into each slab it spans, plane by plane. (Cutting only the
                // reference's box to the slabs builds twice as fast, and traces as fast on
                // Sponza's axis-aligned walls, but cannot see that a slanted triangle's parts
                // have small boxes: it finds no spatial split for a stack of diagonal planks.)
                let tri = self.tri(p);
                let mut rest = b;
                for (i, slab) in boxes.iter_mut().enumerate().take(last).skip(first) {
                    let (l, right) = split_box(&tri, rest, axis, plane(i + 1));
                    *slab = slab.union(l);
                    rest = right;
                }
                boxes[last] = boxes[last].union(rest);
            }
            // Left-to-right sweep, then right to left costing each plane `i`.
            let mut left = [(Box3::EMPTY, 0u32); K];
            let (mut acc, mut count) = (Box3::EMPTY, 0u32);
            for i in 1..K {
                acc = acc.union(boxes[i - 1]);
                count += entries[i - 1];
                left[i] = (acc, count);
            }
            let (mut acc, mut count) = (Box3::EMPTY, 0u32);
            for i in (1..K).rev() {
                acc = acc.union(boxes[i]);
                count += exits[i];
                let (lb, ln) = left[i];
                let pos = plane(i);
                if ln == 0 || count == 0 || !(pos > lo && pos < bounds.max[axis]) {
                    continue;
                }
                let cost =
                    lb.half_area() * self.b.blocks(ln) + acc.half_area() * self.b.blocks(count);
                if best.as_ref().is_none_or(|b| cost < b.cost) {
                    best = Some(Spatial {
                        axis,
                        pos,
                        cost,
                        left: lb,
                        right: acc,
                        nl: ln,
                        nr: count,
                    });
                }
            }
        }
        best
    }

    /// Distributes `r` over the two sides of `s`, clipping straddling references or, where
    /// that is cheaper, keeping them whole on one side (unsplitting). `None` when a side would
    /// be empty or the duplicates exceed `budget`. (A side may keep every reference, with a
    /// smaller box: the budget and the depth limit end the recursion.)
    fn split_spatial(&self, r: &Refs, s: &Spatial, budget: usize) -> Option<(Refs, Refs)> {
        let n = r.len();
        let (mut left, mut right) = (Refs::with_capacity(n), Refs::with_capacity(n));
        let (mut al, mut ar, mut nl, mut nr) = (s.left, s.right, s.nl, s.nr);
        let cost = |a: &Box3, n: u32| a.half_area() * self.b.blocks(n);
        for (&b, &p) in r.boxes.iter().zip(&r.prims) {
            if is_empty(&b) || b.max[s.axis] <= s.pos {
                left.push(b, p);
                continue;
            }
            if b.min[s.axis] >= s.pos {
                right.push(b, p);
                continue;
            }
            let (lb, rb) = split_box(&self.tri(p), b, s.axis, s.pos);
            match (is_empty(&lb), is_empty(&rb)) {
                (true, true) => left.push(b, p),
                (true, false) => right.push(rb, p),
                (false, true) => left.push(lb, p),
                (false, false) => {
                    // Stich et al. 2009, section 4.3: C_split against C_1 (all left) and C_2.
                    let split = cost(&al, nl) + cost(&ar, nr);
                    let all_left = cost(&al.union(b), nl) + cost(&ar, nr.saturating_sub(1));
                    let all_right = cost(&al, nl.saturating_sub(1)) + cost(&ar.union(b), nr);
                    if all_left < split && all_left <= all_right {
                        left.push(b, p);
                        al = al.union(b);
                        nr = nr.saturating_sub(1);
                    } else if all_right < split {
                        right.push(b, p);
                        ar = ar.union(b);
                        nl = nl.saturating_sub(1);
                    } else {
                        left.push(lb, p);
                        right.push(rb, p);
                    }
                }
            }
        }
        let (l, rr) = (left.len(), right.len());
        (l > 0 && rr > 0 && l + rr - n <= budget).then_some((left, right))
    }
}

/// Lays the tree out in depth-first order with siblings adjacent, as [`crate::build`] does.
fn layout(tree: &Tmp) -> Built {
    let mut nodes = vec![BvhNode::UNUSED];
    let mut prims = Vec::new();
    let mut depth = 0;
    let mut todo = vec![(tree, 0usize, 0u32)];
    while let Some((t, at, d)) = todo.pop() {
        depth = depth.max(d);
        match t {
            Tmp::Leaf { bounds, prims: p } => {
                nodes[at] = BvhNode::leaf(bounds.to_aabb(), prims.len() as u32, p.len() as u32);
                prims.extend_from_slice(p);
            }
            Tmp::Inner { bounds, kids } => {
                let first = nodes.len();
                nodes[at] = BvhNode::inner(bounds.to_aabb(), first as u32);
                nodes.extend([BvhNode::UNUSED; 2]);
                // Right first on the stack, so the left subtree is laid out first.
                todo.push((&kids.1, first + 1, d + 1));
                todo.push((&kids.0, first, d + 1));
            }
        }
    }
    Built {
        nodes,
        prims,
        depth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> [Vec3A; 3] {
        [a.into(), b.into(), c.into()]
    }

    /// Splitting a triangle's box at a plane through it gives the boxes of the two clipped
    /// polygons (up to the widening of the crossing points), which together cover the box.
    #[test]
    fn split_box_clips_the_triangle() {
        let t = tri([0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 2.0]);
        let b = Box3 {
            min: Vec3A::ZERO,
            max: Vec3A::new(4.0, 4.0, 2.0),
        };
        let (l, r) = split_box(&t, b, 0, 1.0);
        // Left of x = 1: the polygon (0,0,0) (1,0,0) (1,3,1.5) (0,4,2).
        assert_eq!(l.min, Vec3A::ZERO);
        assert_eq!(l.max.x, 1.0);
        assert!((l.max.y - 4.0).abs() < 1e-5 && (l.max.z - 2.0).abs() < 1e-5);
        // Right of x = 1: (1,0,0) (4,0,0) (1,3,1.5).
        assert_eq!(r.min.x, 1.0);
        assert_eq!(r.max.x, 4.0);
        assert!((r.max.y - 3.0).abs() < 1e-5 && (r.max.z - 1.5).abs() < 1e-5);
        assert!(
            r.max.y >= 3.0 && r.max.z >= 1.5,
            "the crossing point is widened outward"
        );
        // A plane beside the triangle leaves one side empty.
        let (l, r) = split_box(&t, b, 1, -1.0);
        assert!(is_empty(&l));
        assert_eq!(r.min, b.min);
        // Cutting an already clipped reference keeps within its box.
        let part = Box3 {
            min: Vec3A::ZERO,
            max: Vec3A::new(1.0, 4.0, 2.0),
        };
        let (l, r) = split_box(&t, part, 1, 2.0);
        assert!(l.max.x <= 1.0 && r.max.x <= 1.0);
        assert!(r.min.y == 2.0 && l.max.y == 2.0);
    }
}
