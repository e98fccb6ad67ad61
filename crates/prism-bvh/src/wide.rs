//! The 8-wide BVH: a BVH2 collapsed into nodes of up to eight children, whose boxes are tested
//! against a ray in one AVX2 step.
//!
//! Wide BVHs for single rays: Wald, Benthin & Boulos, "Getting Rid of Packets — Efficient SIMD
//! Single-Ray Traversal using Multi-branching BVHs", IEEE Symposium on Interactive Ray Tracing
//! 2008; Ernst & Greiner, "Multi Bounding Volume Hierarchies", same symposium, 2008. The
//! greedy collapse (`Collapse::Greedy`, [`Bvh8`]) follows their rule: starting from a BVH2
//! node's two children, the inner child with the largest surface area is repeatedly replaced by
//! its own two children, until there are eight or only leaves remain. [`crate::TriangleBvh8`]
//! collapses by the SAH-optimal cut instead (`Collapse::Sah`, `wide_sah.rs`), which can also
//! choose the leaf lanes (whole BVH2 subtrees, [`crate::WideLeaves::Chosen`]).
//!
//! ## Node layout ([`Node8`], 256 bytes, 64-byte aligned)
//!
//! | bytes    | field                  | meaning                                             |
//! |----------|------------------------|-----------------------------------------------------|
//! | 0..192   | `bounds: [[f32; 8]; 6]`| rows `min.x, max.x, min.y, max.y, min.z, max.z`, one lane per child (row `r` at bytes `32r..32r+32`) |
//! | 192..224 | `children: [u32; 8]`   | one reference per lane                              |
//! | 224..256 | padding                | to the cache line: a node is exactly four lines     |
//!
//! A child reference is one of:
//! - [`EMPTY_LANE`] (`0xFFFF_FFFF`): no child; the lane's box is `min = +∞, max = −∞`, which
//!   the octant-ordered slab test always misses, so traversal needs no lane count;
//! - a leaf, bit 31 set: bits 28..31 hold `count − 1` (1 to 8 items) and bits 0..28 the index
//!   of the first item (a primitive index for [`Bvh8`], a [`crate::Tri4`] group for
//!   [`crate::TriangleBvh8`]);
//! - otherwise the index of a child node.
//!
//! Node 0 is the root, and every child node has a larger index than its parent (refit walks
//! the array backwards). The traversal tests all eight boxes at once, sorts the hit children
//! near to far by entry distance (the distance's bits with the lane index in the low three
//! bits make one integer key), continues with the nearest and pushes the others.

use prism_math::{Aabb, Ray, Vec3};

use crate::build::{BuildError, BuildParams};
use crate::bvh::{Bvh, BvhNode};
use crate::raybox::{INLINE_STACK, InlineStack, ROBUST_FAR, RayBox, Stack, VecStack};
use crate::tally::Tally;
use crate::validate::{self, ValidateError};
use crate::wide_sah::{Cuts, LeafTerm};

/// A child reference meaning "no child".
pub const EMPTY_LANE: u32 = u32::MAX;
/// The bit that marks a leaf reference.
pub const LEAF_BIT: u32 = 1 << 31;
/// The most items one leaf reference can hold.
pub const MAX_LEAF_ITEMS: u32 = 8;

/// Encodes a leaf of `count` (1..=8) items starting at `first` (< 2²⁸).
#[inline]
pub fn leaf_ref(first: u32, count: u32) -> u32 {
    debug_assert!((1..=MAX_LEAF_ITEMS).contains(&count) && first < 1 << 28);
    LEAF_BIT | ((count - 1) << 28) | first
}

/// Decodes a leaf reference into `(first, count)`.
#[inline]
pub fn decode_leaf(r: u32) -> (u32, u32) {
    (r & 0x0FFF_FFFF, ((r >> 28) & 7) + 1)
}

/// An 8-wide node; see the [module docs](self) for the layout. Aligned to the 64-byte cache
/// line, so that a node is four whole lines (its bounds three, its children the fourth) and
/// a node index becomes an address by a shift (`× 256`) rather than a multiplication
/// (`× 224`): measured in the crate README, "Issue 3, ninth round (the node's size)".
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Node8 {
    /// Rows `min.x, max.x, min.y, max.y, min.z, max.z`, lane `i` for child `i`.
    pub bounds: [[f32; 8]; 6],
    /// Child references (see the module docs).
    pub children: [u32; 8],
}

const _: () = assert!(size_of::<Node8>() == 256 && align_of::<Node8>() == 64);

impl Node8 {
    /// A node with eight empty lanes.
    pub const EMPTY: Node8 = Node8 {
        bounds: [
            [f32::INFINITY; 8],
            [f32::NEG_INFINITY; 8],
            [f32::INFINITY; 8],
            [f32::NEG_INFINITY; 8],
            [f32::INFINITY; 8],
            [f32::NEG_INFINITY; 8],
        ],
        children: [EMPTY_LANE; 8],
    };

    /// The box of lane `i`.
    pub fn lane_bounds(&self, i: usize) -> Aabb {
        let b = &self.bounds;
        Aabb::new(
            Vec3::new(b[0][i], b[2][i], b[4][i]),
            Vec3::new(b[1][i], b[3][i], b[5][i]),
        )
    }

    /// Sets the box of lane `i`.
    pub fn set_lane_bounds(&mut self, i: usize, a: Aabb) {
        for k in 0..3 {
            self.bounds[2 * k][i] = a.min[k];
            self.bounds[2 * k + 1][i] = a.max[k];
        }
    }

    /// Number of non-empty lanes.
    pub fn child_count(&self) -> usize {
        self.children.iter().filter(|&&c| c != EMPTY_LANE).count()
    }

    /// The union of the lanes' boxes.
    pub fn bounds_union(&self) -> Aabb {
        (0..8)
            .filter(|&i| self.children[i] != EMPTY_LANE)
            .fold(Aabb::EMPTY, |b, i| b.union(self.lane_bounds(i)))
    }
}

/// Which code tests the wide nodes and triangle groups.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// Portable Rust, one lane at a time.
    Scalar,
    /// AVX2 (x86-64 only; chosen by [`Kernel::detect`] when the CPU has it).
    Avx2,
}

impl Kernel {
    /// The fastest kernel this CPU supports (runtime detection).
    pub fn detect() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Kernel::Avx2;
        }
        Kernel::Scalar
    }

    /// `self` if this CPU supports it, otherwise [`Kernel::Scalar`].
    pub fn or_supported(self) -> Kernel {
        if self == Kernel::Avx2 && Kernel::detect() != Kernel::Avx2 {
            Kernel::Scalar
        } else {
            self
        }
    }
}

/// The node array of a wide BVH with its worst-case traversal stack depth.
#[derive(Clone, Debug)]
pub(crate) struct Nodes8 {
    pub nodes: Vec<Node8>,
    /// The most entries a traversal can push (the deepest path's sum of `lanes − 1`).
    pub stack_need: usize,
}

/// How a BVH2 is collapsed into 8-wide nodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Collapse {
    /// Open the inner child of largest area while a lane is free (the module docs' rule).
    Greedy,
    /// The cut of least SAH cost ([`crate::wide_sah`]); with a leaf term the leaf lanes are
    /// chosen too (whole subtrees), else they are the BVH2's leaves.
    Sah(Option<LeafTerm>),
}

/// Collapses `bvh2` into 8-wide nodes by the rule `how`. `leaf(first, count)` is called once
/// per leaf lane, in the order the lanes are placed, with the lane's range of
/// [`Bvh::prim_indices`] (a BVH2 leaf's, or a whole subtree's where the collapse chooses the
/// leaves), and returns that lane's reference (from [`leaf_ref`]).
pub(crate) fn collapse(bvh2: &Bvh, how: Collapse, mut leaf: impl FnMut(u32, u32) -> u32) -> Nodes8 {
    let n2 = bvh2.nodes();
    // Each wide node but the root stands for at least one inner BVH2 node of its own.
    let mut nodes = crate::hugepage::vec_with_capacity(n2.len() / 2 + 1);
    nodes.push(Node8::EMPTY);
    let cuts = match how {
        Collapse::Sah(term) => Some(Cuts::new(n2, term.as_ref())),
        Collapse::Greedy => None,
    };
    if n2[0].is_leaf() || cuts.as_ref().is_some_and(Cuts::root_is_leaf) {
        let (first, count) = Cuts::range(n2, 0);
        if count > 0 {
            nodes[0].children[0] = leaf(first, count);
            nodes[0].set_lane_bounds(0, n2[0].bounds());
        }
        return finish(nodes);
    }
    let mut kids = Vec::with_capacity(8);
    let mut todo = vec![(0usize, 0usize)];
    while let Some((i2, i8)) = todo.pop() {
        kids.clear();
        match &cuts {
            Some(cuts) => cuts.lanes(n2, i2, &mut kids),
            None => greedy_lanes(n2, i2, &mut kids),
        }
        for (lane, &k) in kids.iter().enumerate() {
            let is_leaf = match &cuts {
                Some(cuts) => cuts.is_leaf(k),
                None => n2[k].is_leaf(),
            };
            let r = if is_leaf {
                let (first, count) = Cuts::range(n2, k);
                leaf(first, count)
            } else {
                nodes.push(Node8::EMPTY);
                todo.push((k, nodes.len() - 1));
                (nodes.len() - 1) as u32
            };
            nodes[i8].children[lane] = r;
            nodes[i8].set_lane_bounds(lane, n2[k].bounds());
        }
    }
    finish(nodes)
}

/// Appends to `kids` the lanes of the wide node made of inner BVH2 node `i2` by the greedy
/// rule: from its two children, the inner kid of largest area replaced by its two children
/// until there are eight or only leaves.
fn greedy_lanes(n2: &[BvhNode], i2: usize, kids: &mut Vec<usize>) {
    let l = n2[i2].left_or_first as usize;
    // The surface area of each inner kid (computed once per kid), `None` for leaves.
    let area = |k: usize| (!n2[k].is_leaf()).then(|| n2[k].bounds().surface_area());
    let mut areas = [None; 8];
    kids.extend([l, l + 1]);
    areas[0] = area(l);
    areas[1] = area(l + 1);
    while kids.len() < 8 {
        // The last of equally wide kids, as `max_by` picks.
        let widest = (0..kids.len())
            .filter_map(|k| Some((k, areas[k]?)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, _)) = widest else { break };
        let c = n2[kids[k]].left_or_first as usize;
        kids[k] = c;
        areas[k] = area(c);
        areas[kids.len()] = area(c + 1);
        kids.push(c + 1);
    }
}

fn finish(nodes: Vec<Node8>) -> Nodes8 {
    let mut need = vec![0usize; nodes.len()];
    for i in (0..nodes.len()).rev() {
        let n = &nodes[i];
        let below = n
            .children
            .iter()
            .filter(|&&c| c != EMPTY_LANE && c & LEAF_BIT == 0)
            .map(|&c| need[c as usize])
            .max()
            .unwrap_or(0);
        need[i] = n.child_count().saturating_sub(1) + below;
    }
    Nodes8 {
        stack_need: need[0],
        nodes,
    }
}

impl Nodes8 {
    /// Recomputes every lane box: leaves from `leaf_bounds(first, count)`, inner lanes from
    /// their child node.
    pub fn refit(&mut self, leaf_bounds: impl Fn(u32, u32) -> Aabb) {
        for i in (0..self.nodes.len()).rev() {
            for lane in 0..8 {
                let c = self.nodes[i].children[lane];
                if c == EMPTY_LANE {
                    continue;
                }
                let b = if c & LEAF_BIT != 0 {
                    let (first, count) = decode_leaf(c);
                    leaf_bounds(first, count)
                } else {
                    self.nodes[c as usize].bounds_union()
                };
                self.nodes[i].set_lane_bounds(lane, b);
            }
        }
    }

    /// Checks the node structure; `leaf(node, lane, first, count)` checks one leaf (its range
    /// and its items against the lane box).
    pub fn validate(
        &self,
        mut leaf: impl FnMut(usize, Aabb, u32, u32) -> Result<(), ValidateError>,
    ) -> Result<(), ValidateError> {
        let nodes = &self.nodes;
        if nodes.is_empty() {
            return Err(ValidateError::NoRoot);
        }
        let mut reached = vec![false; nodes.len()];
        reached[0] = true;
        let mut todo = vec![0usize];
        while let Some(i) = todo.pop() {
            let n = &nodes[i];
            let children = n.child_count();
            if children == 0 && i != 0 {
                return Err(ValidateError::EmptyInnerNode { node: i, children });
            }
            for lane in 0..8 {
                let c = n.children[lane];
                let b = n.lane_bounds(lane);
                if c == EMPTY_LANE {
                    if !b.is_empty() {
                        return Err(ValidateError::ChildNotContained {
                            node: i,
                            child: lane,
                        });
                    }
                } else if c & LEAF_BIT != 0 {
                    let (first, count) = decode_leaf(c);
                    leaf(i, b, first, count)?;
                } else {
                    validate::reach(&mut reached, i, c as usize)?;
                    if !b.contains_box(&nodes[c as usize].bounds_union()) {
                        return Err(ValidateError::ChildNotContained {
                            node: i,
                            child: lane,
                        });
                    }
                    todo.push(c as usize);
                }
            }
        }
        validate::all_reached(&reached)
    }

    /// Visits the leaves the ray reaches, near first unless `ANY`; see [`Bvh::traverse`].
    #[inline]
    pub fn traverse<const ANY: bool>(
        &self,
        ray: &Ray,
        kernel: Kernel,
        mut leaf: impl FnMut(u32, u32, &mut f32) -> bool,
    ) -> bool {
        self.traverse_tallied::<ANY, ()>(ray, kernel, &mut (), |first, count, t_max, _| {
            leaf(first, count, t_max)
        })
    }

    /// [`Nodes8::traverse`] reporting each node visit to `tally`, which the leaf callback
    /// also receives (to count the primitives it tests).
    #[inline]
    pub fn traverse_tallied<const ANY: bool, T: Tally>(
        &self,
        ray: &Ray,
        kernel: Kernel,
        tally: &mut T,
        leaf: impl FnMut(u32, u32, &mut f32, &mut T) -> bool,
    ) -> bool {
        let rb = RayBox::new(ray);
        let inline = self.stack_need < INLINE_STACK;
        match kernel {
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => {
                // SAFETY: `Kernel::Avx2` is only used when the CPU has AVX2: every constructor
                // of the accelerators stores `Kernel::or_supported()`.
                unsafe {
                    if inline {
                        avx2::traverse::<ANY, _, T>(
                            &self.nodes,
                            &rb,
                            ray.t_max,
                            leaf,
                            &mut InlineStack::<INLINE_STACK>::new(),
                            tally,
                        )
                    } else {
                        avx2::traverse::<ANY, _, T>(
                            &self.nodes,
                            &rb,
                            ray.t_max,
                            leaf,
                            &mut VecStack(Vec::new()),
                            tally,
                        )
                    }
                }
            }
            _ => {
                if inline {
                    traverse_scalar::<ANY, _, T>(
                        &self.nodes,
                        &rb,
                        ray.t_max,
                        leaf,
                        &mut InlineStack::<INLINE_STACK>::new(),
                        tally,
                    )
                } else {
                    traverse_scalar::<ANY, _, T>(
                        &self.nodes,
                        &rb,
                        ray.t_max,
                        leaf,
                        &mut VecStack(Vec::new()),
                        tally,
                    )
                }
            }
        }
    }
}

impl Nodes8 {
    /// [`Nodes8::traverse`] with the AVX2 kernel, for callers that are AVX2 code themselves (so
    /// that their leaf closure is compiled, and inlined, as AVX2 code too).
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn traverse_avx2<const ANY: bool>(
        &self,
        ray: &Ray,
        mut leaf: impl FnMut(u32, u32, &mut f32) -> bool,
    ) -> bool {
        let rb = RayBox::new(ray);
        let leaf = |first, count, t_max: &mut f32, _: &mut ()| leaf(first, count, t_max);
        if self.stack_need < INLINE_STACK {
            avx2::traverse::<ANY, _, ()>(
                &self.nodes,
                &rb,
                ray.t_max,
                leaf,
                &mut InlineStack::<INLINE_STACK>::new(),
                &mut (),
            )
        } else {
            avx2::traverse::<ANY, _, ()>(
                &self.nodes,
                &rb,
                ray.t_max,
                leaf,
                &mut VecStack(Vec::new()),
                &mut (),
            )
        }
    }
}

/// Sorts up to eight keys ascending (insertion sort: the lists are tiny).
#[inline(always)]
pub(crate) fn sort_keys(keys: &mut [u32]) {
    for i in 1..keys.len() {
        let k = keys[i];
        let mut j = i;
        while j > 0 && keys[j - 1] > k {
            keys[j] = keys[j - 1];
            j -= 1;
        }
        keys[j] = k;
    }
}

/// The lane of `mask` (not empty) with the largest key in `tn`, the lowest such lane on a
/// tie: where the any-hit query continues. The keys are [`any_key`]s, `t0 + t1` of each
/// child's entry and exit distances (the middle of the ray's segment inside it, doubled).
/// Its rays (shadow rays) start on a surface, so the children entered first hold that
/// surface, which they must not hit, while the occluders lie further along: the child
/// farthest along finds one sooner (measured against lane order in the crate README's
/// "Performance"; the segment's middle rather than its entry: "Issue 3, seventh round").
#[inline(always)]
pub(crate) fn farthest_lane(mask: u32, tn: &[f32; 8]) -> usize {
    let mut far = mask.trailing_zeros() as usize;
    let mut rest = mask & (mask - 1);
    while rest != 0 {
        let lane = rest.trailing_zeros() as usize;
        if tn[lane] > tn[far] {
            far = lane;
        }
        rest &= rest - 1;
    }
    far
}

/// Pushes the hit children of a node (lanes in `mask`; `tn`: entry distances for closest
/// hit, [`any_key`]s for any hit), continuing with the nearest one (closest hit) or the
/// farthest one ([`farthest_lane`], any hit): returns it.
#[inline(always)]
fn order_children<const ANY: bool, S: Stack>(
    node: &Node8,
    mut mask: u32,
    tn: &[f32; 8],
    stack: &mut S,
) -> u32 {
    if ANY {
        let far = farthest_lane(mask, tn);
        mask &= !(1 << far);
        while mask != 0 {
            let lane = mask.trailing_zeros() as usize;
            stack.push((node.children[lane], 0.0));
            mask &= mask - 1;
        }
        return node.children[far];
    }
    if mask.count_ones() == 2 {
        let a = mask.trailing_zeros() as usize;
        let b = (mask & (mask - 1)).trailing_zeros() as usize;
        let (near, far) = if tn[b] < tn[a] { (b, a) } else { (a, b) };
        stack.push((node.children[far], tn[far]));
        return node.children[near];
    }
    // Non-negative floats order like their bits; the low three bits carry the lane (this
    // rounds the distance down, which keeps the pop-time cull conservative).
    let mut keys = [0u32; 8];
    let mut n = 0;
    while mask != 0 {
        let lane = mask.trailing_zeros();
        keys[n] = (tn[lane as usize].to_bits() & !7) | lane;
        n += 1;
        mask &= mask - 1;
    }
    sort_keys(&mut keys[..n]);
    for &k in keys[1..n].iter().rev() {
        stack.push((node.children[(k & 7) as usize], f32::from_bits(k & !7)));
    }
    node.children[(keys[0] & 7) as usize]
}

/// The any-hit key of a child entered at `t0` and left at `t1` (`t_max` if sooner): `t0 +
/// t1`, the order of [`farthest_lane`] (the same operation as `crate::kernel8`'s, so the
/// same order). Entries in `[0, t_max]` (or `+∞` on a ray without end) never sum to NaN.
#[inline(always)]
pub(crate) fn any_key(t0: f32, t1: f32) -> f32 {
    t0 + t1
}

/// The shared traversal loop: `test(node, t_max)` gives the mask of hit lanes and their entry
/// distances; each test is a node visit for `tally`.
#[inline(always)]
fn traverse_loop<const ANY: bool, S: Stack, T: Tally>(
    nodes: &[Node8],
    mut t_max: f32,
    mut leaf: impl FnMut(u32, u32, &mut f32, &mut T) -> bool,
    stack: &mut S,
    tally: &mut T,
    mut test: impl FnMut(&Node8, f32, &mut [f32; 8]) -> u32,
) -> bool {
    let mut found = false;
    let mut cur = 0u32;
    let mut tn = [0.0f32; 8];
    loop {
        if cur & LEAF_BIT != 0 {
            let (first, count) = decode_leaf(cur);
            if leaf(first, count, &mut t_max, tally) {
                found = true;
                if ANY {
                    return true;
                }
            }
        } else {
            let node = &nodes[cur as usize];
            tally.node();
            let mask = test(node, t_max, &mut tn);
            if mask != 0 {
                cur = if mask & (mask - 1) == 0 {
                    node.children[mask.trailing_zeros() as usize]
                } else {
                    order_children::<ANY, S>(node, mask, &tn, stack)
                };
                continue;
            }
        }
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

/// Portable traversal.
fn traverse_scalar<const ANY: bool, S: Stack, T: Tally>(
    nodes: &[Node8],
    rb: &RayBox,
    t_max: f32,
    leaf: impl FnMut(u32, u32, &mut f32, &mut T) -> bool,
    stack: &mut S,
    tally: &mut T,
) -> bool {
    let near = [rb.neg[0], 2 + rb.neg[1], 4 + rb.neg[2]];
    let far = [1 - rb.neg[0], 3 - rb.neg[1], 5 - rb.neg[2]];
    traverse_loop::<ANY, S, T>(nodes, t_max, leaf, stack, tally, |node, t_max, tn| {
        let mut mask = 0;
        for (lane, tn) in tn.iter_mut().enumerate() {
            let mut t0 = 0.0f32;
            let mut t1 = t_max;
            for k in 0..3 {
                // `f32::max`/`min` ignore a NaN operand (a ray in a slab's plane).
                t0 = t0.max((node.bounds[near[k]][lane] - rb.origin[k]) * rb.inv_dir[k]);
                t1 = t1.min((node.bounds[far[k]][lane] - rb.origin[k]) * rb.inv_dir[k]);
            }
            *tn = if ANY { any_key(t0, t1) } else { t0 };
            mask |= u32::from(t0 <= t1 * ROBUST_FAR) << lane;
        }
        mask
    })
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use std::arch::x86_64::*;

    use super::{Node8, traverse_loop};
    use crate::raybox::{ROBUST_FAR, RayBox, Stack};
    use crate::tally::Tally;

    #[inline]
    #[target_feature(enable = "avx2")]
    fn load(row: &[f32; 8]) -> __m256 {
        // SAFETY: `row` is a valid, readable `[f32; 8]`: exactly the 32 bytes `loadu` reads
        // (it has no alignment requirement).
        unsafe { _mm256_loadu_ps(row.as_ptr()) }
    }

    /// The traversal with the eight box tests of a node in one AVX2 step.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn traverse<const ANY: bool, S: Stack, T: Tally>(
        nodes: &[Node8],
        rb: &RayBox,
        t_max: f32,
        leaf: impl FnMut(u32, u32, &mut f32, &mut T) -> bool,
        stack: &mut S,
        tally: &mut T,
    ) -> bool {
        let o = rb.origin.map(|x| _mm256_set1_ps(x));
        let inv = rb.inv_dir.map(|x| _mm256_set1_ps(x));
        let near = [rb.neg[0], 2 + rb.neg[1], 4 + rb.neg[2]];
        let far = [1 - rb.neg[0], 3 - rb.neg[1], 5 - rb.neg[2]];
        let robust = _mm256_set1_ps(ROBUST_FAR);
        traverse_loop::<ANY, S, T>(nodes, t_max, leaf, stack, tally, |node, t_max, tn| {
            let b = &node.bounds;
            let slab =
                |row: usize, k: usize| _mm256_mul_ps(_mm256_sub_ps(load(&b[row]), o[k]), inv[k]);
            // `max_ps`/`min_ps` return their second operand when one is NaN (a ray lying in a
            // slab's plane): the accumulator goes second, so NaN distances are ignored, as in
            // the scalar test.
            let t0 = _mm256_max_ps(
                slab(near[2], 2),
                _mm256_max_ps(
                    slab(near[1], 1),
                    _mm256_max_ps(slab(near[0], 0), _mm256_setzero_ps()),
                ),
            );
            let t1 = _mm256_min_ps(
                slab(far[2], 2),
                _mm256_min_ps(
                    slab(far[1], 1),
                    _mm256_min_ps(slab(far[0], 0), _mm256_set1_ps(t_max)),
                ),
            );
            let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(t0, _mm256_mul_ps(t1, robust));
            // The any-hit keys are `super::any_key`'s, lane-wise.
            let key = if ANY { _mm256_add_ps(t0, t1) } else { t0 };
            // SAFETY: `tn` is a writable `[f32; 8]`, exactly the 32 bytes `storeu` writes.
            unsafe { _mm256_storeu_ps(tn.as_mut_ptr(), key) };
            _mm256_movemask_ps(hit) as u32
        })
    }
}

/// An 8-wide BVH over primitives known by their boxes, queried with a closure like [`Bvh`]
/// (a TLAS over instances and shapes, say). Built as a BVH2 and collapsed.
#[derive(Clone, Debug)]
pub struct Bvh8 {
    nodes: Nodes8,
    /// Primitive indices in leaf order; leaf items index this array.
    prim_indices: Vec<u32>,
    kernel: Kernel,
}

impl Bvh8 {
    /// The default build for [`Bvh8`]: binned SAH with leaves of up to 4 primitives.
    pub fn params() -> BuildParams {
        BuildParams {
            max_leaf_size: 4,
            ..BuildParams::default()
        }
    }

    /// Builds over `prim_bounds` (see [`Bvh::build`]); `params.max_leaf_size` must be at most
    /// [`MAX_LEAF_ITEMS`].
    pub fn build(prim_bounds: &[Aabb], params: &BuildParams) -> Result<Self, BuildError> {
        if params.max_leaf_size > MAX_LEAF_ITEMS {
            return Err(BuildError::InvalidParams(
                "Bvh8 leaves hold at most 8 primitives",
            ));
        }
        let bvh2 = Bvh::build(prim_bounds, params)?;
        Self::from_bvh2(&bvh2)
    }

    /// Collapses a BVH2; its leaves must hold at most [`MAX_LEAF_ITEMS`] primitives.
    pub fn from_bvh2(bvh2: &Bvh) -> Result<Self, BuildError> {
        if bvh2
            .nodes()
            .iter()
            .any(|n| n.is_leaf() && n.count > MAX_LEAF_ITEMS)
        {
            return Err(BuildError::InvalidParams(
                "Bvh8 leaves hold at most 8 primitives",
            ));
        }
        let mut prim_indices = Vec::with_capacity(bvh2.len());
        let nodes = collapse(bvh2, Collapse::Greedy, |first_prim, count| {
            let first = prim_indices.len() as u32;
            let range = first_prim as usize..(first_prim + count) as usize;
            prim_indices.extend_from_slice(&bvh2.prim_indices()[range]);
            leaf_ref(first, count)
        });
        Ok(Self {
            nodes,
            prim_indices,
            kernel: Kernel::detect(),
        })
    }

    /// The same tree, queried with `kernel` (if this CPU supports it).
    pub fn with_kernel(mut self, kernel: Kernel) -> Self {
        self.kernel = kernel.or_supported();
        self
    }

    /// The kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The nodes, root first (layout in the [module docs](self)).
    pub fn nodes(&self) -> &[Node8] {
        &self.nodes.nodes
    }

    /// Primitive indices in leaf order: a leaf `(first, count)` covers
    /// `prim_indices()[first..first + count]`.
    pub fn prim_indices(&self) -> &[u32] {
        &self.prim_indices
    }

    /// Updates the boxes for moved primitives, same topology (see [`Bvh::refit`]).
    pub fn refit(&mut self, prim_bounds: &[Aabb]) -> Result<(), BuildError> {
        if prim_bounds.len() != self.prim_indices.len() {
            return Err(BuildError::PrimitiveCountChanged {
                expected: self.prim_indices.len(),
                found: prim_bounds.len(),
            });
        }
        let prims = &self.prim_indices;
        self.nodes.refit(|first, count| {
            prims[first as usize..(first + count) as usize]
                .iter()
                .fold(Aabb::EMPTY, |b, &p| b.union(prim_bounds[p as usize]))
        });
        Ok(())
    }

    /// Checks every invariant ([`ValidateError`]) against the primitive boxes.
    pub fn validate(&self, prim_bounds: &[Aabb]) -> Result<(), ValidateError> {
        let prims = &self.prim_indices;
        if prims.len() != prim_bounds.len() {
            return Err(ValidateError::PrimitiveCountMismatch {
                expected: prim_bounds.len(),
                found: prims.len(),
            });
        }
        let mut seen = validate::Seen::new(prim_bounds.len());
        self.nodes.validate(|node, lane_box, first, count| {
            let (first, end) = (first as usize, (first + count) as usize);
            if end > prims.len() {
                return Err(ValidateError::LeafRangeOutOfBounds {
                    node,
                    first,
                    end,
                    len: prims.len(),
                });
            }
            for (pos, &p) in prims[first..end].iter().enumerate() {
                seen.mark(first + pos, p)?;
                if !lane_box.contains_box(&prim_bounds[p as usize]) {
                    return Err(ValidateError::PrimitiveNotContained { node, prim: p });
                }
            }
            Ok(())
        })?;
        seen.finish()
    }

    /// The closest primitive along `ray`; the contract of [`Bvh::closest_hit`].
    pub fn closest_hit(
        &self,
        ray: &Ray,
        mut intersect: impl FnMut(u32, &Ray) -> Option<f32>,
    ) -> Option<(u32, f32)> {
        let mut r = *ray;
        let mut best = None;
        self.nodes
            .traverse::<false>(ray, self.kernel, |first, count, t_max| {
                let mut hit = false;
                for &p in &self.prim_indices[first as usize..(first + count) as usize] {
                    r.t_max = *t_max;
                    if let Some(t) = intersect(p, &r)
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

    /// True when `occluded(prim, ray)` holds for some primitive; the contract of
    /// [`Bvh::any_hit`].
    pub fn any_hit(&self, ray: &Ray, mut occluded: impl FnMut(u32, &Ray) -> bool) -> bool {
        self.nodes
            .traverse::<true>(ray, self.kernel, |first, count, _| {
                self.prim_indices[first as usize..(first + count) as usize]
                    .iter()
                    .any(|&p| occluded(p, ray))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn farthest_lane_takes_the_largest_key_and_the_lowest_lane_on_ties() {
        let tn = [0.0, 3.0, 1.0, 3.0, 9.0, 2.0, 0.5, 7.0];
        assert_eq!(farthest_lane(0b0000_0001, &tn), 0);
        assert_eq!(farthest_lane(0b0000_1111, &tn), 1);
        assert_eq!(farthest_lane(0b0010_1100, &tn), 3);
        assert_eq!(farthest_lane(0b1110_0101, &tn), 7);
        assert_eq!(farthest_lane(0xFF, &tn), 4);
    }

    /// The any-hit traversal continues with the child whose segment of the ray has its middle
    /// farthest along (`t0 + t1`), not the one entered last, and pops the others in the
    /// reverse of lane order; closest hit visits near first. Both kernels, leaf by leaf.
    #[test]
    fn any_hit_continues_with_the_farthest_segment_middle() {
        let mut node = Node8::EMPTY;
        // Along +x from 0 (t = x): lane 0 [1, 2] (key 3), lane 1 [0.5, 9] (9.5, entered
        // before lanes 0 and 2), lane 2 [3, 4] (7, entered last), lane 3 [−1, 0.2] (0.2).
        for (lane, (lo, hi)) in [(1.0, 2.0), (0.5, 9.0), (3.0, 4.0), (-1.0, 0.2)]
            .into_iter()
            .enumerate()
        {
            node.set_lane_bounds(
                lane,
                Aabb::new(Vec3::new(lo, -1.0, -1.0), Vec3::new(hi, 1.0, 1.0)),
            );
            node.children[lane] = leaf_ref(lane as u32, 1);
        }
        let nodes = finish(vec![node]);
        let ray = Ray::segment(Vec3::new(0.0, 0.1, -0.2), Vec3::X, 10.0);
        for kernel in [Kernel::Scalar, Kernel::detect()] {
            let visits = |any: bool| {
                let mut order = Vec::new();
                let leaf = |first: u32, _: u32, _: &mut f32| {
                    order.push(first);
                    false
                };
                if any {
                    nodes.traverse::<true>(&ray, kernel, leaf);
                } else {
                    nodes.traverse::<false>(&ray, kernel, leaf);
                }
                order
            };
            assert_eq!(visits(true), [1, 3, 2, 0], "{kernel:?}");
            assert_eq!(visits(false), [3, 1, 0, 2], "{kernel:?}");
        }
    }

    #[test]
    fn node8_layout_and_leaf_refs() {
        assert_eq!(size_of::<Node8>(), 256);
        assert_eq!(std::mem::offset_of!(Node8, children), 192);
        for (first, count) in [(0, 1), (5, 8), ((1 << 28) - 1, 3)] {
            let r = leaf_ref(first, count);
            assert!(r & LEAF_BIT != 0 && r != EMPTY_LANE);
            assert_eq!(decode_leaf(r), (first, count));
        }
    }

    #[test]
    fn the_simd_kernel_is_chosen_where_the_cpu_has_it() {
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            Kernel::detect() == Kernel::Avx2,
            std::arch::is_x86_feature_detected!("avx2")
        );
        assert_eq!(Kernel::Scalar.or_supported(), Kernel::Scalar);
    }

    #[test]
    fn keys_sort() {
        let mut k = [5, 3, 9, 1, 1, 0];
        sort_keys(&mut k);
        assert_eq!(k, [0, 1, 1, 3, 5, 9]);
    }
}
