//! The binned SAH builder.
//!
//! Top-down construction with the surface area heuristic (MacDonald & Booth, "Heuristics for
//! ray tracing using space subdivision", The Visual Computer 6, 1990), evaluated on `bins`
//! equal-width bins of the centroid bounds along each axis (Wald, "On fast Construction of
//! SAH-based Bounding Volume Hierarchies", IEEE Symposium on Interactive Ray Tracing 2007).
//!
//! For a node of surface area `A` holding `N` primitives, a split into `(A_L, N_L)` and
//! `(A_R, N_R)` costs `C_t·A + C_i·(A_L·B(N_L) + A_R·B(N_R))` and a leaf `C_i·A·B(N)` (both
//! scaled by `A`), where `B(n) = ⌈n / leaf_block⌉` counts the blocks of primitives a leaf test
//! touches (1 for scalar primitives, 4 for the 4-wide triangle kernel of the wide BVH). A node
//! becomes a leaf when no split is cheaper and it holds at most `max_leaf_size` primitives.
//!
//! Subtrees over more than [`BuildParams::parallel_threshold`] primitives are built in parallel
//! with rayon, and so is the binning of large nodes. The result does not depend on the number of
//! threads: bin merging uses only `min`, `max` and integer sums (exact and associative), and
//! the nodes are laid out in one order defined by the tree alone: depth first, siblings
//! adjacent, the pair of a node's children placed when the node is split (pre-order), so a
//! subtree's descendants are one contiguous run. A sequential build appends to the final array
//! directly; a right subtree built in parallel appends to its own array, which is moved behind
//! the left subtree's run with its child indices shifted.

use glam::IVec4;
use prism_math::{Aabb, Vec3A, Vec4};
use rayon::prelude::*;
use thiserror::Error;

use crate::bvh::BvhNode;

/// The most primitives a BVH may hold (leaf ranges and node indices are 32-bit, and the wide
/// BVH keeps one bit of each reference for the leaf flag).
pub const MAX_PRIMITIVES: usize = 1 << 28;

/// Parameters of the binned SAH build. [`Default`] gives the values documented per field.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildParams {
    /// Number of centroid bins per axis (Wald 2007 finds 16 close to a full sweep), rounded up
    /// to 4, 8, 16 or 32. Nodes of up to 4 (16) primitives use at most 4 (8) bins. Default 16.
    pub bins: usize,
    /// The largest leaf: nodes with more primitives are always split. Default 8.
    pub max_leaf_size: u32,
    /// `C_t`, the cost of one node visit in units of `C_i`. Default 1.
    pub traversal_cost: f32,
    /// `C_i`, the cost of one block of primitive tests. Default 1.
    pub intersection_cost: f32,
    /// Primitives tested together by one leaf-test step (`B(n) = ⌈n / leaf_block⌉` in the
    /// cost). Default 1.
    pub leaf_block: u32,
    /// Below this depth splits follow the SAH; below it, nodes are split in the middle of their
    /// primitive range, so that every tree is at most `max_sah_depth + 28` levels deep whatever
    /// the input. Default 64 (never reached on ordinary meshes).
    pub max_sah_depth: u32,
    /// Subtrees with at least this many primitives are built in parallel. Default 4096.
    pub parallel_threshold: usize,
    /// Object splits only, or spatial splits too (triangle accelerators only). Default
    /// [`BuildQuality::Fast`].
    pub quality: BuildQuality,
    /// How the 8-wide triangle BVH's collapse forms its leaf lanes ([`crate::TriangleBvh8`]
    /// only; the BVH2 builders reject anything else). Default [`WideLeaves::Bvh2`].
    pub wide_leaves: WideLeaves,
}

/// Which leaf lanes [`crate::TriangleBvh8`]'s SAH collapse (`wide_sah.rs`) makes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum WideLeaves {
    /// Each leaf of the BVH2 (built to leaves of at most `max_leaf_size`) is one leaf lane;
    /// the collapse chooses only the wide nodes.
    #[default]
    Bvh2,
    /// The collapse chooses the leaves (Ylitie, Karras & Laine 2017, §4.1, with its leaf
    /// term): the BVH2 is built down to leaves of at most `bvh2_leaf_size` primitives, and a
    /// subtree of at most `max_leaf_size` triangles becomes one leaf lane where its cost
    /// `group_cost·⌈n/4⌉·A` (groups of four) is the least, against keeping it as a wide node
    /// (`A` + its lanes') or opening it into its children's lanes.
    Chosen {
        /// The BVH2's largest leaf (at least 1, at most `max_leaf_size`).
        bvh2_leaf_size: u32,
        /// One 4-triangle group test in units of one wide-node test (finite, above 0).
        group_cost: f32,
    },
}

/// Which splits the builder considers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BuildQuality {
    /// Binned SAH over primitive centroids (object splits): every primitive in exactly one
    /// leaf. Fast to build, and the only choice for boxes and instances.
    #[default]
    Fast,
    /// The split BVH ([`crate::sbvh`], Stich et al. 2009): where object splits leave the
    /// children overlapping, planes that cut triangles too, a triangle then appearing in
    /// several leaves each with the box of its part. Slower to build, fewer nodes visited
    /// on meshes of long or uneven triangles; triangle accelerators only ([`crate::TriangleBvh8`]).
    High,
}

impl Default for BuildParams {
    fn default() -> Self {
        Self {
            bins: 16,
            max_leaf_size: 8,
            traversal_cost: 1.0,
            intersection_cost: 1.0,
            leaf_block: 1,
            max_sah_depth: 64,
            parallel_threshold: 4096,
            quality: BuildQuality::Fast,
            wide_leaves: WideLeaves::Bvh2,
        }
    }
}

/// Why a BVH could not be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BuildError {
    /// More primitives than [`MAX_PRIMITIVES`].
    #[error("{count} primitives exceed the BVH limit of {MAX_PRIMITIVES}")]
    TooManyPrimitives {
        /// How many were given.
        count: usize,
    },
    /// A triangle's vertex index is past the end of the vertex array.
    #[error("triangle {triangle} refers to vertex {index}, but there are only {vertices} vertices")]
    VertexIndexOutOfRange {
        /// The triangle.
        triangle: usize,
        /// The offending index.
        index: u32,
        /// Length of the vertex array.
        vertices: usize,
    },
    /// A refit was given a different number of primitives than the tree was built over.
    #[error("refit with {found} primitives, but the BVH was built over {expected}")]
    PrimitiveCountChanged {
        /// Count at build time.
        expected: usize,
        /// Count given to the refit.
        found: usize,
    },
    /// A parameter is out of its documented range.
    #[error("invalid build parameter: {0}")]
    InvalidParams(&'static str),
}

/// Nodes below this size bin sequentially.
const PARALLEL_BINNING: usize = 1 << 16;

const MAX_BINS: usize = 32;

/// `K` bins per axis. `K` is a constant so that small nodes can use few bins (and clear and
/// sweep only those). Boxes and counts apart: a bin's box is 32 bytes, one shift to index.
struct Bins<const K: usize> {
    /// Per axis, the box of each bin's primitives.
    boxes: [[Box3; K]; 3],
    /// Per axis, the number of primitives in each bin.
    counts: [[u32; K]; 3],
}

impl<const K: usize> Bins<K> {
    fn new() -> Self {
        Self {
            boxes: [[Box3::EMPTY; K]; 3],
            counts: [[0; K]; 3],
        }
    }

    fn merge(mut self, other: Self) -> Self {
        for (da, sa) in self.boxes.iter_mut().zip(&other.boxes) {
            for (d, s) in da.iter_mut().zip(sa) {
                *d = d.union(*s);
            }
        }
        for (da, sa) in self.counts.iter_mut().zip(&other.counts) {
            for (d, s) in da.iter_mut().zip(sa) {
                *d += s;
            }
        }
        self
    }
}

/// The bins of one plane position on the three axes, transposed: lane `a` of each vector
/// belongs to axis `a`'s bin (lane 3 is unused), so the SAH sweep treats the axes at once.
#[derive(Clone, Copy)]
struct BinsSoa {
    /// Rows `min.x, min.y, min.z`.
    min: [Vec4; 3],
    /// Rows `max.x, max.y, max.z`.
    max: [Vec4; 3],
    count: IVec4,
}

impl BinsSoa {
    const EMPTY: BinsSoa = BinsSoa {
        min: [Vec4::INFINITY; 3],
        max: [Vec4::NEG_INFINITY; 3],
        count: IVec4::ZERO,
    };

    /// Lane-wise [`Box3::union`] (the same operations in the same operand order) and the sum
    /// of the counts.
    #[inline(always)]
    fn union(&self, o: &BinsSoa) -> BinsSoa {
        BinsSoa {
            min: [0, 1, 2].map(|c| self.min[c].min(o.min[c])),
            max: [0, 1, 2].map(|c| self.max[c].max(o.max[c])),
            count: self.count + o.count,
        }
    }

    /// Lane-wise [`Box3::half_area`]: `e.x·e.y + e.y·e.z + e.z·e.x` with `e` the extent
    /// clamped at 0, in that order.
    #[inline(always)]
    fn half_area(&self) -> Vec4 {
        let e = [0, 1, 2].map(|c| (self.max[c] - self.min[c]).max(Vec4::ZERO));
        e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
    }
}

/// A box as two `Vec3A`, the builder's working form.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Box3 {
    pub min: Vec3A,
    pub max: Vec3A,
}

impl Box3 {
    pub const EMPTY: Box3 = Box3 {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
    };

    #[inline]
    pub fn union(self, o: Box3) -> Box3 {
        Box3 {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    #[inline]
    pub fn grow(self, p: Vec3A) -> Box3 {
        Box3 {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// Half the surface area; 0 for an empty box (whose extent is negative).
    #[inline]
    pub fn half_area(&self) -> f32 {
        let e = (self.max - self.min).max(Vec3A::ZERO);
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    pub fn to_aabb(self) -> Aabb {
        Aabb::new(self.min.into(), self.max.into())
    }
}

/// Truncates three lanes to integers. On x86-64, one SSE2 conversion (NaN and out-of-range
/// lanes give `i32::MIN`): the build's hottest line, several times cheaper than three
/// saturating `as` casts.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
#[inline]
fn trunc3(f: Vec3A) -> [i32; 3] {
    use std::arch::x86_64::*;
    // SAFETY: these intrinsics only need SSE2, which this code is compiled for (the `cfg`
    // above; SSE2 is part of the x86-64 baseline); they touch no memory.
    unsafe {
        let i = _mm_cvttps_epi32(f.into());
        [
            _mm_cvtsi128_si32(i),
            _mm_cvtsi128_si32(_mm_shuffle_epi32::<1>(i)),
            _mm_cvtsi128_si32(_mm_shuffle_epi32::<2>(i)),
        ]
    }
}

/// Truncates three lanes to integers (saturating casts; NaN gives 0).
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
#[inline]
fn trunc3(f: Vec3A) -> [i32; 3] {
    [f.x as i32, f.y as i32, f.z as i32]
}

/// The binning frame of one node: centroid-bounds minimum and bins-per-unit scale per axis.
#[derive(Clone, Copy)]
pub(crate) struct Frame {
    origin: Vec3A,
    scale: Vec3A,
    /// Axes with a usable extent.
    usable: [bool; 3],
    /// The last bin, `K − 1`, in every lane.
    last: Vec3A,
}

impl Frame {
    fn new(centroids: Box3, k: usize) -> Self {
        let e = centroids.max - centroids.min;
        let mut scale = Vec3A::ZERO;
        let mut usable = [false; 3];
        for a in 0..3 {
            let s = k as f32 / e[a];
            if e[a] > 0.0 && s.is_finite() {
                scale[a] = s;
                usable[a] = true;
            }
        }
        Self {
            origin: centroids.min,
            scale,
            usable,
            last: Vec3A::splat((k - 1) as f32),
        }
    }

    /// The bins of a centroid along the three axes. Binning and partition both use this
    /// expression (lane-wise IEEE arithmetic, the same whichever lane is read), so they agree.
    #[inline]
    fn bins(&self, c: Vec3A) -> [usize; 3] {
        // `c ≥ origin`, so `f ≥ 0`, clamped to the last bin before the truncation (which then
        // equals clamping after it, in one operation for the three lanes); a NaN (from an
        // empty primitive box) lands in the last bin, the same in binning and partition.
        let f = ((c - self.origin) * self.scale).min(self.last);
        trunc3(f).map(|i| i as u32 as usize)
    }

    /// The bin of a centroid along `axis`.
    #[inline]
    fn bin(&self, c: Vec3A, axis: usize) -> usize {
        self.bins(c)[axis]
    }
}

pub(crate) struct Split {
    axis: usize,
    /// Primitives in bins `< bin` go left.
    bin: usize,
    /// `A_L·B(N_L) + A_R·B(N_R)`.
    pub cost: f32,
    /// The left child's box.
    pub left: Box3,
    /// The right child's box.
    pub right: Box3,
}

/// The builder works on primitive boxes reordered along with the primitive indices (rather
/// than through them), so binning and partitioning read memory in order.
pub(crate) struct Builder {
    pub params: BuildParams,
}

#[inline]
pub(crate) fn centroid(b: &Box3) -> Vec3A {
    0.5 * (b.min + b.max)
}

/// The output of a build: nodes in depth-first order (siblings adjacent) and the primitive
/// index array the leaves point into.
pub(crate) struct Built {
    pub nodes: Vec<BvhNode>,
    pub prims: Vec<u32>,
    pub depth: u32,
}

/// Checks `params` and the primitive count.
pub(crate) fn check(params: &BuildParams, count: usize) -> Result<(), BuildError> {
    if count > MAX_PRIMITIVES {
        return Err(BuildError::TooManyPrimitives { count });
    }
    if params.max_leaf_size == 0 {
        return Err(BuildError::InvalidParams(
            "max_leaf_size must be at least 1",
        ));
    }
    if params.leaf_block == 0 {
        return Err(BuildError::InvalidParams("leaf_block must be at least 1"));
    }
    if !(params.traversal_cost >= 0.0 && params.intersection_cost > 0.0) {
        return Err(BuildError::InvalidParams(
            "traversal_cost must be >= 0 and intersection_cost > 0",
        ));
    }
    if let WideLeaves::Chosen {
        bvh2_leaf_size,
        group_cost,
    } = params.wide_leaves
    {
        if !(1..=params.max_leaf_size).contains(&bvh2_leaf_size) {
            return Err(BuildError::InvalidParams(
                "bvh2_leaf_size must be at least 1 and at most max_leaf_size",
            ));
        }
        if !(group_cost > 0.0 && group_cost.is_finite()) {
            return Err(BuildError::InvalidParams(
                "group_cost must be finite and above 0",
            ));
        }
    }
    Ok(())
}

/// Refuses the options only [`crate::TriangleBvh8`] has (spatial splits, chosen leaves) for a
/// plain BVH2 build.
pub(crate) fn binary_only(params: &BuildParams) -> Result<(), BuildError> {
    if params.quality != BuildQuality::Fast {
        return Err(BuildError::InvalidParams(
            "spatial splits (BuildQuality::High) need the triangles: build a TriangleBvh8",
        ));
    }
    if params.wide_leaves != WideLeaves::Bvh2 {
        return Err(BuildError::InvalidParams(
            "leaves chosen by the collapse (WideLeaves::Chosen) need a TriangleBvh8",
        ));
    }
    Ok(())
}

/// The builder's box of a primitive box: a box with a NaN corner is treated as empty (it can
/// hold no hit anyway).
#[inline]
fn to_box(b: &Aabb) -> Box3 {
    if b.min.is_nan() || b.max.is_nan() {
        Box3::EMPTY
    } else {
        Box3 {
            min: b.min.into(),
            max: b.max.into(),
        }
    }
}

/// The builder's boxes of `items`, `bounds` applied to each (in parallel for large inputs).
pub(crate) fn boxes_of<T: Sync>(items: &[T], bounds: impl Fn(&T) -> Aabb + Sync) -> Vec<Box3> {
    let mut refs = crate::hugepage::vec_with_capacity(items.len());
    if items.len() >= PARALLEL_BINNING {
        refs.par_extend(items.par_iter().map(|t| to_box(&bounds(t))));
    } else {
        refs.extend(items.iter().map(|t| to_box(&bounds(t))));
    }
    refs
}

/// Builds over primitive boxes. `params` must have passed [`check`].
pub(crate) fn build(prim_bounds: &[Aabb], params: &BuildParams) -> Built {
    build_boxes(boxes_of(prim_bounds, |b| *b), params)
}

/// Builds over the builder's boxes ([`boxes_of`]), which it reorders. `params` must have
/// passed [`check`].
pub(crate) fn build_boxes(mut refs: Vec<Box3>, params: &BuildParams) -> Built {
    let n = refs.len();
    if n == 0 {
        return Built {
            nodes: vec![BvhNode::leaf(Aabb::EMPTY, 0, 0)],
            prims: Vec::new(),
            depth: 0,
        };
    }
    let builder = Builder::new(params);
    let mut prims: Vec<u32> = crate::hugepage::vec_with_capacity(n);
    prims.extend(0..n as u32);
    let (root_bounds, root_centroids) = bounds_of(&refs);
    // At most `2n − 1` nodes; the capacity is only address space until nodes are written.
    let mut nodes = crate::hugepage::vec_with_capacity(2 * n - 1);
    nodes.push(BvhNode::UNUSED);
    let parallel = rayon::current_num_threads() > 1;
    let (root, depth) = builder.build_node(
        &mut refs,
        &mut prims,
        0,
        root_bounds,
        root_centroids,
        0,
        &mut nodes,
        parallel,
    );
    nodes[0] = root;
    Built {
        nodes,
        prims,
        depth,
    }
}

/// Bounds and centroid bounds of a set of boxes.
pub(crate) fn bounds_of(refs: &[Box3]) -> (Box3, Box3) {
    let fold = |(b, c): (Box3, Box3), r: &Box3| (b.union(*r), c.grow(centroid(r)));
    let merge = |(b0, c0): (Box3, Box3), (b1, c1): (Box3, Box3)| (b0.union(b1), c0.union(c1));
    let empty = (Box3::EMPTY, Box3::EMPTY);
    if refs.len() >= PARALLEL_BINNING {
        refs.par_chunks(PARALLEL_BINNING / 4)
            .map(|c| c.iter().fold(empty, fold))
            .reduce(|| empty, merge)
    } else {
        refs.iter().fold(empty, fold)
    }
}

impl Builder {
    /// A builder with `params` (which must have passed [`check`]), the bin count rounded as
    /// [`BuildParams::bins`] documents.
    pub fn new(params: &BuildParams) -> Self {
        let mut params = params.clone();
        params.bins = params.bins.clamp(2, MAX_BINS).next_power_of_two().max(4);
        Self { params }
    }

    #[inline]
    pub fn blocks(&self, n: u32) -> f32 {
        let b = self.params.leaf_block;
        if b.is_power_of_two() {
            ((n + b - 1) >> b.trailing_zeros()) as f32
        } else {
            n.div_ceil(b) as f32
        }
    }

    /// Fills `bins` with `prims`.
    fn bin_prims<const K: usize>(&self, prims: &[Box3], frame: &Frame, bins: &mut Bins<K>) {
        let fill = |bins: &mut Bins<K>, chunk: &[Box3]| {
            for &b in chunk {
                let idx = frame.bins(centroid(&b));
                for (axis, &i) in idx.iter().enumerate() {
                    let bin = &mut bins.boxes[axis][i];
                    *bin = bin.union(b);
                    bins.counts[axis][i] += 1;
                }
            }
        };
        if prims.len() >= PARALLEL_BINNING {
            *bins = prims
                .par_chunks(PARALLEL_BINNING / 4)
                .map(|chunk| {
                    let mut b = Bins::new();
                    fill(&mut b, chunk);
                    b
                })
                .reduce(Bins::new, Bins::merge);
        } else {
            fill(bins, prims);
        }
    }

    /// The cheapest binned split, if any plane separates the primitives. Nodes of up to 4 (16)
    /// primitives use at most 4 (8) bins, larger ones `params.bins`.
    pub fn find_split(&self, prims: &[Box3], centroids: Box3) -> Option<(Split, Frame)> {
        let n = prims.len();
        let k = if n <= 4 {
            4
        } else if n <= 16 {
            8
        } else {
            MAX_BINS
        };
        match k.min(self.params.bins) {
            4 => self.find_split_k::<4>(prims, centroids),
            8 => self.find_split_k::<8>(prims, centroids),
            16 => self.find_split_k::<16>(prims, centroids),
            _ => self.find_split_k::<32>(prims, centroids),
        }
    }

    #[inline(never)]
    fn find_split_k<const K: usize>(
        &self,
        prims: &[Box3],
        centroids: Box3,
    ) -> Option<(Split, Frame)> {
        let frame = Frame::new(centroids, K);
        if !frame.usable.iter().any(|&u| u) {
            return None;
        }
        let mut bins = std::mem::MaybeUninit::<Bins<K>>::uninit();
        let p = bins.as_mut_ptr();
        for axis in 0..3 {
            for i in 0..K {
                // SAFETY: `p` points to writable, suitably aligned storage for a `Bins<K>`;
                // each box is written (not read or dropped: `Box3` is plain `Copy` data)
                // through a raw place, so no reference to uninitialised memory is formed.
                unsafe { std::ptr::addr_of_mut!((*p).boxes[axis][i]).write(Box3::EMPTY) };
            }
        }
        // SAFETY: as above, for the counts (plain integers), all at once.
        unsafe { std::ptr::addr_of_mut!((*p).counts).write([[0; K]; 3]) };
        // SAFETY: all `3·K` boxes and counts, which are all of `Bins<K>`'s fields, were
        // written above.
        let bins = unsafe { bins.assume_init_mut() };
        self.bin_prims(prims, &frame, bins);
        let plane = self.sweep(bins);
        let mut best: Option<(usize, usize, f32)> = None;
        for axis in 0..3 {
            if !frame.usable[axis] {
                continue;
            }
            for i in (1..K).rev() {
                let (cost, both_sides) = plane[i];
                if both_sides[axis] && best.is_none_or(|b| cost[axis] < b.2) {
                    best = Some((axis, i, cost[axis]));
                }
            }
        }
        let (axis, bin, cost) = best?;
        let side = |r: std::ops::Range<usize>| {
            bins.boxes[axis][r]
                .iter()
                .fold(Box3::EMPTY, |a, b| a.union(*b))
        };
        Some((
            Split {
                axis,
                bin,
                cost,
                left: side(0..bin),
                right: side(bin..K),
            },
            frame,
        ))
    }

    /// The SAH cost `A_L·B(N_L) + A_R·B(N_R)` of every plane `i` (between bins `i − 1` and
    /// `i`, `1 ≤ i < K`) on all three axes, and whether both its sides hold primitives: a
    /// left-to-right sweep accumulating `A_L·B(N_L)`, then a right-to-left one adding
    /// `A_R·B(N_R)`. The three axes run in the lanes of one vector (the bins transposed into
    /// structure-of-arrays form first); each lane performs exactly the scalar operations of
    /// [`Box3::union`], [`Box3::half_area`] and [`Builder::blocks`] in their order, so the
    /// costs are those of one axis at a time, bit for bit.
    #[inline(always)]
    fn sweep<const K: usize>(&self, bins: &Bins<K>) -> [([f32; 4], [bool; 3]); K] {
        // Lane `a` of row `c`: component `c` of the bin's box on axis `a`.
        let soa: [BinsSoa; K] = std::array::from_fn(|i| {
            let [x, y, z] = [&bins.boxes[0][i], &bins.boxes[1][i], &bins.boxes[2][i]];
            let row = |f: fn(&Box3) -> f32| Vec4::new(f(x), f(y), f(z), 0.0);
            let n = |axis: usize| bins.counts[axis][i] as i32;
            BinsSoa {
                min: [row(|b| b.min.x), row(|b| b.min.y), row(|b| b.min.z)],
                max: [row(|b| b.max.x), row(|b| b.max.y), row(|b| b.max.z)],
                count: IVec4::new(n(0), n(1), n(2), 0),
            }
        });
        let mut out = [([0.0; 4], [false; 3]); K];
        let mut left_cost = [Vec4::ZERO; K];
        let mut left_n = [IVec4::ZERO; K];
        let mut acc = BinsSoa::EMPTY;
        for i in 1..K {
            acc = acc.union(&soa[i - 1]);
            left_n[i] = acc.count;
            left_cost[i] = acc.half_area() * self.blocks4(acc.count);
        }
        let mut acc = BinsSoa::EMPTY;
        for i in (1..K).rev() {
            acc = acc.union(&soa[i]);
            let cost = left_cost[i] + acc.half_area() * self.blocks4(acc.count);
            let both = acc.count.cmpne(IVec4::ZERO) & left_n[i].cmpne(IVec4::ZERO);
            out[i] = (cost.to_array(), [both.x, both.y, both.z]);
        }
        out
    }

    /// [`Builder::blocks`] of four counts (each below 2³¹), lane by lane.
    #[inline(always)]
    fn blocks4(&self, n: IVec4) -> Vec4 {
        let b = self.params.leaf_block;
        if b.is_power_of_two() {
            // `(n + b − 1) >> log2(b)`, converted exactly as the scalar `u32 as f32` (the
            // values are below 2³¹, where signed and unsigned conversion agree).
            ((n + IVec4::splat(b as i32 - 1)) >> IVec4::splat(b.trailing_zeros() as i32)).as_vec4()
        } else {
            let a = n.to_array().map(|n| self.blocks(n as u32));
            Vec4::from_array(a)
        }
    }

    /// Partitions `prims` by `split`, returning the left count and both sides' centroid bounds.
    pub fn partition(
        &self,
        refs: &mut [Box3],
        prims: &mut [u32],
        split: &Split,
        frame: &Frame,
    ) -> (usize, Box3, Box3) {
        let (mut lc, mut rc) = (Box3::EMPTY, Box3::EMPTY);
        let (mut i, mut j) = (0, prims.len());
        while i < j {
            let c = centroid(&refs[i]);
            if frame.bin(c, split.axis) < split.bin {
                lc = lc.grow(c);
                i += 1;
            } else {
                rc = rc.grow(c);
                j -= 1;
                refs.swap(i, j);
                prims.swap(i, j);
            }
        }
        (i, lc, rc)
    }

    /// Builds the subtree over `prims` (which start at `first` in the final primitive array):
    /// returns its root node and the depth of its deepest leaf, and appends its descendants to
    /// `out` in depth-first order (child indices are positions in `out`). `parallel`: build
    /// large subtrees under `rayon::join` (the nodes are the same either way).
    #[allow(clippy::too_many_arguments)]
    fn build_node(
        &self,
        refs: &mut [Box3],
        prims: &mut [u32],
        first: u32,
        bounds: Box3,
        centroids: Box3,
        depth: u32,
        out: &mut Vec<BvhNode>,
        parallel: bool,
    ) -> (BvhNode, u32) {
        let n = prims.len();
        let p = &self.params;
        let must_split = n as u32 > p.max_leaf_size;
        // A node of at most `leaf_block` primitives is one block as a leaf (cost `C_i·A`), and
        // any split costs at least `C_t·A + C_i·(A_L + A_R)`: no cheaper when `C_t ≥ C_i` (and
        // the SAH is often a tenth of the build's work at these nodes).
        let never_cheaper = n as u32 <= p.leaf_block && p.traversal_cost >= p.intersection_cost;
        let split = if n == 1 || depth >= p.max_sah_depth || (never_cheaper && !must_split) {
            None
        } else {
            self.find_split(refs, centroids)
        };
        let parts = match split {
            Some((s, frame)) => {
                let leaf_cost = p.intersection_cost * bounds.half_area() * self.blocks(n as u32);
                let split_cost =
                    p.traversal_cost * bounds.half_area() + p.intersection_cost * s.cost;
                if split_cost < leaf_cost || must_split {
                    let (nl, lc, rc) = self.partition(refs, prims, &s, &frame);
                    Some((nl, s.left, lc, s.right, rc))
                } else {
                    None
                }
            }
            None if must_split => {
                // No plane separates the centroids (or the depth limit is reached): split the
                // range in the middle.
                let nl = n / 2;
                let (l, r) = refs.split_at(nl);
                let (lb, lc) = bounds_of(l);
                let (rb, rc) = bounds_of(r);
                Some((nl, lb, lc, rb, rc))
            }
            None => None,
        };
        let Some((nl, lb, lc, rb, rc)) = parts else {
            return (BvhNode::leaf(bounds.to_aabb(), first, n as u32), depth);
        };
        let nr = n - nl;
        // The children's pair, filled in once both are built.
        let at = out.len();
        out.extend([BvhNode::UNUSED; 2]);
        let (lp, rp) = prims.split_at_mut(nl);
        let (lr, rr) = refs.split_at_mut(nl);
        let d = depth + 1;
        let r_first = first + nl as u32;
        let ((l, dl), (r, dr)) = if parallel && nl.min(nr) >= p.parallel_threshold {
            let (left, (right, below)) = rayon::join(
                || self.build_node(lr, lp, first, lb, lc, d, out, true),
                || {
                    let mut below = Vec::with_capacity(2 * nr - 2);
                    let right = self.build_node(rr, rp, r_first, rb, rc, d, &mut below, true);
                    (right, below)
                },
            );
            // The right subtree's run goes behind the left one's: its inner nodes' child
            // indices move by as much.
            let shift = out.len() as u32;
            let moved = |mut node: BvhNode| {
                if node.count == 0 {
                    node.left_or_first += shift;
                }
                node
            };
            out.extend(below.into_iter().map(moved));
            (left, (moved(right.0), right.1))
        } else {
            let left = self.build_node(lr, lp, first, lb, lc, d, out, parallel);
            let right = self.build_node(rr, rp, r_first, rb, rc, d, out, parallel);
            (left, right)
        };
        out[at] = l;
        out[at + 1] = r;
        (BvhNode::inner(bounds.to_aabb(), at as u32), dl.max(dr))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(x: f32) -> Box3 {
        Box3 {
            min: Vec3A::new(x, 0.0, 0.0),
            max: Vec3A::new(x + 1.0, 1.0, 1.0),
        }
    }

    /// The bins start empty at every evaluation (they are cleared in place, by raw writes):
    /// an evaluation right after one over other boxes, on the same stack, gives exactly the
    /// split of its own two boxes.
    #[test]
    fn find_split_starts_from_empty_bins() {
        let b = Builder::new(&BuildParams::default());
        let centroids_of = |r: &[Box3]| bounds_of(r).1;
        for k_prims in [2usize, 10, 40] {
            // Dirty the stack with an evaluation over a spread of boxes with as many bins.
            let many: Vec<Box3> = (0..k_prims).map(|i| cube(3.0 * i as f32 - 50.0)).collect();
            assert!(b.find_split(&many, centroids_of(&many)).is_some());
            // Then `k_prims` boxes in two tight clusters, far apart on x.
            let two: Vec<Box3> = (0..k_prims)
                .map(|i| cube(if i % 2 == 0 { 0.0 } else { 10.0 }))
                .collect();
            let (s, _) = b.find_split(&two, centroids_of(&two)).expect("separable");
            assert_eq!(s.axis, 0);
            assert_eq!((s.left.min, s.left.max), (cube(0.0).min, cube(0.0).max));
            assert_eq!((s.right.min, s.right.max), (cube(10.0).min, cube(10.0).max));
            let half = k_prims.div_ceil(2) as f32;
            assert_eq!(s.cost, 3.0 * half + 3.0 * (k_prims as f32 - half));
        }
    }
}
