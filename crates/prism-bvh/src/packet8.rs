//! 16-ray packets through [`crate::TriangleBvh8`] (AVX2): one traversal for a packet of
//! coherent rays (neighbouring primary rays, shadow rays toward one light), with hits bit for
//! bit those of the one-ray kernels.
//!
//! **Node test: interval arithmetic** (Wald et al., "Ray tracing deformable scenes using
//! dynamic bounding volume hierarchies", TOG 2007; Boulos et al. 2007): the packet's
//! origins and inverse directions are bounded per axis by intervals, and one 8-wide test of
//! a node's boxes bounds the entry and exit distances of *every* ray of the packet, so a node
//! costs one test whatever the number of rays. The bounds are conservative in floating point,
//! not only in exact arithmetic: each ray's slab distance is `fl(fl(b − o)·inv)`, rounding is
//! monotone, so `fl(fl(b − o_max)·inv_min)` (with the sign cases below) is never above it; a
//! box any ray of the packet enters under the one-ray test is entered by the packet. For this
//! the packet needs, per axis, one sign of direction for all its rays (then the axis is
//! mirrored so that all directions are positive; negation is exact, so the mirrored slab
//! distances are the same numbers) and finite nonzero components. An any-hit packet traces
//! the rays of its majority octant (per axis, the sign most of its rays have), when there are
//! at least [`MIN_TRACED`] of them; the others (the far side of a light) are left to the
//! caller, one ray at a time, and so are whole packets with fewer. A closest-hit packet is
//! traced only when all its rays share one octant (partial packets of scattered rays, most
//! diffuse ones, were slower than their rays alone); otherwise all are left to the caller.
//!
//! **Leaves: the rays that enter them.** A leaf the packet enters is tested against each ray
//! with the one-ray box test (eight rays per AVX2 step, the same arithmetic as
//! [`crate::kernel8`], with that ray's closest hit so far), and only the rays that enter it
//! test its triangles. Where at least four of the eight rays of a half of the packet enter a
//! leaf, its triangles are tested one at a time against the half's rays in one step
//! ([`crate::ray_lanes`]: the triangle kernel with the rays in the lanes, the same operations
//! lane by lane, the barycentrics from the same step); the other rays test the leaf's
//! triangle groups with the one-ray SIMD triangle kernel. Every ray therefore tests, among
//! others, every triangle its one-ray traversal tests, with the kernel's arithmetic: it finds
//! the same closest `t`, bit for bit, and the same triangle unless two are hit at exactly that
//! `t`. A ray tested alone is prepared for the
//! triangle kernel at the first leaf it enters ([`Prepared`], once per leaf for its new rays,
//! outside the loop over rays and groups), and a closest hit's barycentrics are computed once,
//! at the end, from the edge functions alone ([`barycentrics`], the kernel's own operations).
//! An any-hit packet also tests each inner node it pops with the one-ray box test of its
//! unoccluded rays and skips it when none enters (a box no ray enters holds no triangle any
//! of them hits before its `t_max`: the box test is conservative, so this changes no answer).
//! The FMA form of the per-ray box test (Embree's `b·inv − o·inv`, made conservative) was
//! measured and dropped: the crate README has its proof and figures.
//!
//! **Incoherent packets give up.** The shared box test pays off only while many rays enter
//! the leaves it reaches; a packet of rays from scattered origins (shadow rays from scattered hit points,
//! whose origin interval spans much of the scene) reaches far more leaves than any of its
//! rays, each entered by one or two. [`Coherence`] keeps the running mean of the rays that
//! enter each leaf the packet reaches; once it falls below [`MIN_ACTIVE`] (after
//! [`WARMUP`] leaves), traversal stops and the caller finishes the unresolved rays one at a
//! time, each from its closest hit so far (the one-ray query with `t_max` shortened to it
//! finds exactly the nearer hits, if any: the result is still the one-ray answer). Any-hit
//! packets instead finish each unoccluded ray alone from the packet's stack
//! ([`finish_alone`]): only the subtrees the packet has not searched yet, each entered by that
//! ray's own box test, so the nodes and leaves searched before giving up are not searched
//! again. Packets
//! from one origin (camera rays) never give up: their box test is loose only by the spread
//! of directions, and they measured at least even with one-ray traversal even where few
//! rays enter each leaf (the bunny subdivided twice: 0.6 per leaf).

use std::arch::x86_64::*;
use std::mem::MaybeUninit;

use prism_math::{Ray, Vec3};

use crate::ray_lanes::Lanes;
use crate::raybox::ROBUST_FAR;
use crate::tri4::Tri4;
use crate::tri4::sse::{self, Ray4, closest_lane_packet};
use crate::triangle::{WatertightRay, barycentrics};
use crate::triangle_bvh8::PACKET;
use crate::wide::{LEAF_BIT, Node8, decode_leaf};

/// The closest triangle of one ray: `(group, lane, t, b1, b2)`, `b1`, `b2` the barycentric
/// weights of its vertices 1 and 2.
pub(crate) type GroupHit = (u32, u32, f32, f32, f32);

// `transpose` reads a `Ray` as eight floats: origin x, y, z, direction x, y, z, `t_max`,
// `time`.
const _: () = assert!(
    size_of::<Ray>() == 32
        && std::mem::offset_of!(Ray, origin) == 0
        && std::mem::offset_of!(Ray, dir) == 12
        && std::mem::offset_of!(Ray, t_max) == 24
        && std::mem::offset_of!(Ray, time) == 28
        && size_of::<Vec3>() == 12
        && std::mem::offset_of!(Vec3, x) == 0
        && std::mem::offset_of!(Vec3, y) == 4
        && std::mem::offset_of!(Vec3, z) == 8
);

/// The origins and directions of the 16 rays by axis (`o[k][i]`, `d[k][i]`): two 8 × 8
/// transpositions in registers (unpack, shuffle, lane permute) of the rays read as eight
/// floats each, instead of 96 scalar loads and stores.
#[inline]
#[target_feature(enable = "avx2")]
fn transpose(rays: &[Ray; PACKET]) -> ([[f32; PACKET]; 3], [[f32; PACKET]; 3]) {
    let mut o = [[0.0f32; PACKET]; 3];
    let mut d = [[0.0f32; PACKET]; 3];
    for h in 0..2 {
        // SAFETY: `rays[8h + j]` is a readable `Ray`, 32 bytes of eight `f32` (the layout
        // asserted above): exactly what `loadu` reads.
        let r: [__m256; 8] = std::array::from_fn(|j| unsafe {
            _mm256_loadu_ps((&rays[8 * h + j] as *const Ray).cast())
        });
        let t: [__m256; 8] = std::array::from_fn(|j| {
            let (a, b) = (r[j & !1], r[j | 1]);
            if j & 1 == 0 {
                _mm256_unpacklo_ps(a, b)
            } else {
                _mm256_unpackhi_ps(a, b)
            }
        });
        // Within each 128-bit half: `t[4q + p]` holds floats (2p, 2p + 1) of rays 4q..4q+3
        // interleaved; shuffle them into one float per ray.
        let u: [__m256; 8] = std::array::from_fn(|j| {
            let (q, p) = (j / 4, j % 4);
            let (a, b) = (t[4 * q + p / 2], t[4 * q + 2 + p / 2]);
            if p % 2 == 0 {
                _mm256_shuffle_ps::<0x44>(a, b)
            } else {
                _mm256_shuffle_ps::<0xEE>(a, b)
            }
        });
        // Float `f` of the eight rays: `u[f % 4]` (rays 0–3) and `u[4 + f % 4]` (rays 4–7),
        // low halves for f < 4, high halves otherwise.
        let col = |f: usize| {
            let (a, b) = (u[f % 4], u[4 + f % 4]);
            if f < 4 {
                _mm256_permute2f128_ps::<0x20>(a, b)
            } else {
                _mm256_permute2f128_ps::<0x31>(a, b)
            }
        };
        for k in 0..3 {
            // SAFETY: `o[k][8h..8h + 8]` and `d[k][8h..8h + 8]` are 8 writable floats: the 32
            // bytes `storeu` writes.
            unsafe {
                _mm256_storeu_ps(o[k][8 * h..].as_mut_ptr(), col(k));
                _mm256_storeu_ps(d[k][8 * h..].as_mut_ptr(), col(3 + k));
            }
        }
    }
    (o, d)
}

/// A packet prepared for the box tests: per axis, the rays' origins and inverse directions
/// in two halves of eight (for the per-ray test), their intervals mirrored so that every
/// direction is positive and broadcast (for the interval test), and the octant.
struct Packet {
    o: [[__m256; 2]; 3],
    /// The directions, as `o` (for [`Rays16`]).
    d: [[__m256; 2]; 3],
    inv: [[__m256; 2]; 3],
    /// Per axis, broadcast: the origin bound subtracted from the near plane (the largest
    /// origin; the smallest where the directions are negative) and the two inverse
    /// directions it is multiplied by (the extremes, largest |1/d| first).
    near: [[__m256; 3]; 3],
    /// As `near`, for the far plane (the smallest origin, or the largest; smallest |1/d|
    /// first).
    far: [[__m256; 3]; 3],
    /// Per axis: the directions are negative (enter through the `max` plane).
    neg: [bool; 3],
    /// Whether all rays start at one point (camera rays): then the shared box test is loose
    /// only by the directions' spread, and the packet never gives up (see [`Coherence`]).
    one_origin: bool,
}

impl Packet {
    /// The packet of `rays` and the rays it traces (bit `i` for ray `i`): those whose
    /// directions have, per axis, the sign most rays have, with nonzero components of finite
    /// inverse and a finite origin. The other lanes hold a copy of a traced ray (so that the
    /// intervals are those of the traced rays alone); callers give them `t_max = −∞`, so that
    /// they enter nothing, and trace them one at a time. `None` when fewer than
    /// [`MIN_TRACED`] rays qualify.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(rays: &[Ray; PACKET]) -> Option<(Self, u32)> {
        let (mut o, mut d) = transpose(rays);
        let load = |v: &[f32; PACKET], h: usize| {
            // SAFETY: `v[8h..8h + 8]` is in bounds of the 16 floats (h < 2): the 32 bytes
            // `loadu` reads (no alignment requirement).
            unsafe { _mm256_loadu_ps(v[8 * h..].as_ptr()) }
        };
        let sign = _mm256_set1_ps(-0.0);
        let inf = _mm256_set1_ps(f32::INFINITY);
        // Per axis, the rays' direction signs and inverse directions (IEEE division, as the
        // one-ray kernels' `1 / d`); and the rays with a non-finite |o| or |1/d| (a zero or
        // tiny d gives an infinite inverse).
        let inverses = |d: &[[f32; PACKET]; 3], o: &[[f32; PACKET]; 3]| {
            let mut signs = [0u32; 3];
            let mut bad = 0u32;
            let mut iv = [[_mm256_setzero_ps(); 2]; 3];
            for k in 0..3 {
                for (h, iv_h) in iv[k].iter_mut().enumerate() {
                    let dk = load(&d[k], h);
                    signs[k] |= (_mm256_movemask_ps(dk) as u32) << (8 * h);
                    let inv = _mm256_div_ps(_mm256_set1_ps(1.0), dk);
                    let not_finite = _mm256_or_ps(
                        _mm256_cmp_ps::<_CMP_NLT_UQ>(_mm256_andnot_ps(sign, inv), inf),
                        _mm256_cmp_ps::<_CMP_NLT_UQ>(_mm256_andnot_ps(sign, load(&o[k], h)), inf),
                    );
                    bad |= (_mm256_movemask_ps(not_finite) as u32) << (8 * h);
                    *iv_h = inv;
                }
            }
            (signs, bad, iv)
        };
        let all = (1u32 << PACKET) - 1;
        let (signs, bad, mut iv) = inverses(&d, &o);
        // The majority sign per axis (ties: positive).
        let neg = signs.map(|s| s.count_ones() > PACKET as u32 / 2);
        let traced = (0..3).fold(all & !bad, |m, k| {
            m & if neg[k] { signs[k] } else { !signs[k] }
        });
        if traced.count_ones() < MIN_TRACED {
            return None;
        }
        if traced != all {
            let j = traced.trailing_zeros() as usize;
            for i in (0..PACKET).filter(|&i| traced >> i & 1 == 0) {
                for k in 0..3 {
                    o[k][i] = o[k][j];
                    d[k][i] = d[k][j];
                }
            }
            iv = inverses(&d, &o).2;
        }
        let ov = o.map(|ok| [load(&ok, 0), load(&ok, 1)]);
        let dv = d.map(|dk| [load(&dk, 0), load(&dk, 1)]);
        // Mirrored: −o and |1/d| (exact negations).
        let mut iv_m = iv;
        let mut ov_m = ov;
        for k in 0..3 {
            let flip = if neg[k] { sign } else { _mm256_setzero_ps() };
            for h in 0..2 {
                iv_m[k][h] = _mm256_andnot_ps(sign, iv[k][h]);
                ov_m[k][h] = _mm256_xor_ps(ov[k][h], flip);
            }
        }
        // Horizontal minimum and maximum of the 16 lanes, broadcast.
        let hmin = |v: [__m256; 2]| {
            let m = _mm256_min_ps(v[0], v[1]);
            let m = _mm256_min_ps(m, _mm256_permute2f128_ps::<1>(m, m));
            let m = _mm256_min_ps(m, _mm256_shuffle_ps::<0b01_00_11_10>(m, m));
            _mm256_min_ps(m, _mm256_shuffle_ps::<0b10_11_00_01>(m, m))
        };
        let hmax = |v: [__m256; 2]| {
            let m = _mm256_max_ps(v[0], v[1]);
            let m = _mm256_max_ps(m, _mm256_permute2f128_ps::<1>(m, m));
            let m = _mm256_max_ps(m, _mm256_shuffle_ps::<0b01_00_11_10>(m, m));
            _mm256_max_ps(m, _mm256_shuffle_ps::<0b10_11_00_01>(m, m))
        };
        let (o_lo, o_hi) = (ov_m.map(hmin), ov_m.map(hmax));
        let (inv_lo, inv_hi) = (iv_m.map(hmin), iv_m.map(hmax));
        let one_origin = (0..3)
            .all(|k| _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(o_lo[k], o_hi[k])) == 0xFF);
        // The interval test's operands unmirrored (see `node_test`): the mirrored bounds
        // negated back on mirrored axes.
        let flip = neg.map(|n| if n { sign } else { _mm256_setzero_ps() });
        let back = |v: __m256, k: usize| _mm256_xor_ps(v, flip[k]);
        let near =
            std::array::from_fn(|k| [back(o_hi[k], k), back(inv_hi[k], k), back(inv_lo[k], k)]);
        let far =
            std::array::from_fn(|k| [back(o_lo[k], k), back(inv_lo[k], k), back(inv_hi[k], k)]);
        Some((
            Self {
                o: ov,
                d: dv,
                inv: iv,
                near,
                far,
                neg,
                one_origin,
            },
            traced,
        ))
    }

    /// The bounds rows of the near and far planes of axis `k` (`min`, `max` row; swapped
    /// when the packet's directions are negative along it).
    #[inline(always)]
    fn rows(&self, k: usize) -> (usize, usize) {
        let neg = usize::from(self.neg[k]);
        (2 * k + neg, 2 * k + 1 - neg)
    }

    /// Row `row` of `node`'s bounds.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn row(&self, node: &Node8, row: usize) -> __m256 {
        // SAFETY: `bounds[row]` is a readable `[f32; 8]`: the 32 bytes `loadu` reads.
        unsafe { _mm256_loadu_ps(node.bounds[row].as_ptr()) }
    }

    /// The mask of `node`'s lanes that some ray of the packet may enter before `t_max` (the
    /// largest closest-hit distance of the packet), and lower bounds of their entry
    /// distances: interval arithmetic (see the module docs).
    ///
    /// In the mirrored frame (all directions positive) the entry bound along an axis is
    /// `min(n·inv_hi, n·inv_lo)` with `n = b' − o'_hi`: the smallest numerator times the
    /// smallest 1/d when it is ≥ 0, the largest when negative, the smaller of the two products
    /// either way (rounding is monotone and 0 < inv_lo ≤ inv_hi; a NaN numerator makes both
    /// NaN); the exit bound `max(f·inv_lo, f·inv_hi)`, `f = b' − o'_lo`. On a mirrored axis
    /// it is computed unmirrored, on the bounds as stored: `b' − o'` is `−(b − o)` exactly
    /// and the products are the same numbers, so no bound row is negated. (Only an exact
    /// zero `b − o` differs, +0 instead of −0, and its products are ±0: the entry
    /// distance, at least +0, is the same, and ±0 compare equal.) The three axes' bounds are
    /// combined as a tree (two steps deep, not three), NaNs dropped as before: every bound
    /// goes first into a maximum or minimum whose second operand is never NaN.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn node_test(&self, node: &Node8, t_max: f32) -> (u32, [f32; 8]) {
        let zero = _mm256_setzero_ps();
        let t_max = _mm256_set1_ps(t_max);
        let bounds = |k: usize| {
            let (near, far) = self.rows(k);
            let [o, a, b] = self.near[k];
            let n = _mm256_sub_ps(self.row(node, near), o);
            let lower = _mm256_min_ps(_mm256_mul_ps(n, a), _mm256_mul_ps(n, b));
            let [o, a, b] = self.far[k];
            let f = _mm256_sub_ps(self.row(node, far), o);
            let upper = _mm256_max_ps(_mm256_mul_ps(f, a), _mm256_mul_ps(f, b));
            (lower, upper)
        };
        let [(l0, u0), (l1, u1), (l2, u2)] = [bounds(0), bounds(1), bounds(2)];
        let t0 = _mm256_max_ps(
            _mm256_max_ps(l2, _mm256_max_ps(l0, zero)),
            _mm256_max_ps(l1, zero),
        );
        let t1 = _mm256_min_ps(
            _mm256_min_ps(u2, _mm256_min_ps(u0, t_max)),
            _mm256_min_ps(u1, t_max),
        );
        let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(t0, _mm256_mul_ps(t1, _mm256_set1_ps(ROBUST_FAR)));
        let mut tn = [0.0f32; 8];
        // SAFETY: `tn` is a writable `[f32; 8]`, exactly the 32 bytes `storeu` writes.
        unsafe { _mm256_storeu_ps(tn.as_mut_ptr(), t0) };
        (_mm256_movemask_ps(hit) as u32, tn)
    }

    /// The rays (bit `i` for ray `i`) that enter lane `lane` of `node` before their own
    /// `t_max[i]`: the one-ray box test of [`crate::kernel8`], eight rays per step (same
    /// operations in the same order on the same, unmirrored, origins and inverse directions:
    /// the same answer). The plane rows come from the octant's signs, so the compiler sees
    /// they are in bounds.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn rays_entering(&self, node: &Node8, lane: usize, t_max: &[f32; PACKET]) -> u32 {
        let b = &node.bounds;
        let planes = |k: usize| {
            let (near, far) = self.rows(k);
            (_mm256_set1_ps(b[near][lane]), _mm256_set1_ps(b[far][lane]))
        };
        let [(n0, f0), (n1, f1), (n2, f2)] = [planes(0), planes(1), planes(2)];
        // Whether the rays of half `h` enter, from their slab distances.
        let enter = |h: usize, [n0, n1, n2]: [__m256; 3], [f0, f1, f2]: [__m256; 3]| {
            // SAFETY: `t_max[8h..8h + 8]` is in bounds (h < 2): the 32 bytes `loadu` reads.
            let tm = unsafe { _mm256_loadu_ps(t_max[8 * h..].as_ptr()) };
            let t0 = _mm256_max_ps(
                n2,
                _mm256_max_ps(n1, _mm256_max_ps(n0, _mm256_setzero_ps())),
            );
            let t1 = _mm256_min_ps(f2, _mm256_min_ps(f1, _mm256_min_ps(f0, tm)));
            let hit =
                _mm256_cmp_ps::<_CMP_LE_OQ>(t0, _mm256_mul_ps(t1, _mm256_set1_ps(ROBUST_FAR)));
            (_mm256_movemask_ps(hit) as u32) << (8 * h)
        };
        let (o, inv) = (&self.o, &self.inv);
        let mut mask = 0;
        for h in 0..2 {
            let d = |b: __m256, k: usize| _mm256_mul_ps(_mm256_sub_ps(b, o[k][h]), inv[k][h]);
            mask |= enter(
                h,
                [d(n0, 0), d(n1, 1), d(n2, 2)],
                [d(f0, 0), d(f1, 1), d(f2, 2)],
            );
        }
        mask
    }
}

/// Capacity of the packet stack: a node pushes its hit lanes and the next pop takes one, so
/// the stack holds at most one entry more than the one-ray kernels' (`stack_need`), which the
/// callers check is below [`crate::kernel8::STACK`].
const STACK: usize = crate::kernel8::STACK + 8;

/// The traversal stack: `(lower entry distance bits << 32) | (node << 3 | lane)`. Its
/// slots start uninitialised (zeroing them was a 1 KiB `memset` per packet); every slot below
/// `len` has been written.
struct Stack {
    len: usize,
    items: [MaybeUninit<u64>; STACK],
}

impl Stack {
    #[inline(always)]
    fn new() -> Self {
        Self {
            len: 0,
            items: [const { MaybeUninit::uninit() }; STACK],
        }
    }

    #[inline(always)]
    fn push(&mut self, node: u32, lane: u32, dist: f32) {
        // Bounds-checked: a wrong `stack_need` panics instead of corrupting anything.
        self.items[self.len] =
            MaybeUninit::new(u64::from(dist.to_bits()) << 32 | u64::from(node << 3 | lane));
        self.len += 1;
    }

    /// The entries, bottom first.
    #[inline(always)]
    fn entries(&self) -> &[u64] {
        // SAFETY: the slots below `len` have been written (`push`, `push_sorted`), and
        // `MaybeUninit<u64>` has the layout of `u64`.
        unsafe { &*(std::ptr::from_ref(&self.items[..self.len]) as *const [u64]) }
    }

    /// Pops entries until one is entered (by some ray) no later than `t_max` (widened).
    #[inline(always)]
    fn pop_within(&mut self, t_max: f32) -> Option<(u32, usize)> {
        let limit = t_max * ROBUST_FAR;
        while self.len != 0 {
            self.len -= 1;
            // SAFETY: the slot below the old `len` has been written.
            let e = unsafe { self.items[self.len].assume_init() };
            if f32::from_bits((e >> 32) as u32) <= limit {
                let r = e as u32;
                return Some((r >> 3, (r & 7) as usize));
            }
        }
        None
    }

    /// [`Stack::push_sorted`], then the pop of the entry on top, without storing and loading
    /// it where one or two lanes are hit: the entry the next pop would take, `(node, lane)`.
    /// It passes the pop-time cull: a lane is hit only if its entry distance is at most
    /// `fl(t1·ROBUST_FAR)` with `t1` at most the packet's `t_max`, and the cull keeps entries
    /// up to `fl(t_max·ROBUST_FAR)` (rounding is monotone; the entry's distance is only
    /// rounded down). So the traversal visits the same nodes in the same order.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn push_but_next<const FAR_FIRST: bool>(
        &mut self,
        node: u32,
        mask: u32,
        tn: &[f32; 8],
    ) -> (u32, usize) {
        let first = mask.trailing_zeros();
        let rest = mask & (mask - 1);
        if rest == 0 {
            return (node, first as usize);
        }
        if rest & (rest - 1) == 0 {
            let second = rest.trailing_zeros();
            let key = |l: u32| (tn[l as usize].to_bits() & !7) | l;
            let (a, b) = (key(first), key(second));
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            let (stays, next) = if FAR_FIRST { (lo, hi) } else { (hi, lo) };
            self.push(node, stays & 7, f32::from_bits(stays & !7));
            return (node, (next & 7) as usize);
        }
        self.push_sorted::<FAR_FIRST>(node, mask, tn);
        self.len -= 1;
        // SAFETY: `push_sorted` wrote the slot below the old `len` (three or more entries).
        let r = unsafe { self.items[self.len].assume_init() } as u32;
        (r >> 3, (r & 7) as usize)
    }

    /// Pushes the lanes of `node` in `mask` (not empty), far first, so that the nearest is
    /// popped next (`FAR_FIRST`: near first, so that the farthest is popped next): the
    /// order of sorting the keys `(distance bits & !7) | lane` ascending (non-negative floats
    /// order like their bits; rounding the distance down keeps the pop-time cull
    /// conservative). Branch-free: the eight keys (`u32::MAX` for lanes not in `mask`, which
    /// sort last) go through a sorting network in one register ([`sort8`]), and all eight
    /// entries are stored, of which the first `popcount(mask)` count. (The scalar loop over
    /// the lanes and its insertion sort were 16 % of the mispredicted branches of Sponza
    /// shadow packets, `callgrind --branch-sim=yes`.)
    #[inline]
    #[target_feature(enable = "avx2")]
    fn push_sorted<const FAR_FIRST: bool>(&mut self, node: u32, mask: u32, tn: &[f32; 8]) {
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let hit = _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(mask as i32), bits), bits);
        // SAFETY: `tn` is a readable `[f32; 8]`: exactly the 32 bytes `loadu` reads.
        let d = _mm256_castps_si256(unsafe { _mm256_loadu_ps(tn.as_ptr()) });
        let keys = _mm256_or_si256(_mm256_and_si256(d, _mm256_set1_epi32(!7)), lanes);
        let keys = sort8(_mm256_blendv_epi8(_mm256_set1_epi32(-1), keys, hit));
        let n = mask.count_ones() as usize;
        // Near first: ascending as sorted; far first: the first `n` reversed.
        let keys = if FAR_FIRST {
            keys
        } else {
            let rev = _mm256_and_si256(
                _mm256_sub_epi32(_mm256_set1_epi32(n as i32 - 1), lanes),
                _mm256_set1_epi32(7),
            );
            _mm256_permutevar8x32_epi32(keys, rev)
        };
        // Entries `(key & !7) << 32 | node << 3 | (key & 7)`, as `push` makes them.
        let entry = |k: __m128i| {
            let k = _mm256_cvtepu32_epi64(k);
            _mm256_or_si256(
                _mm256_slli_epi64::<32>(_mm256_and_si256(k, _mm256_set1_epi64x(!7))),
                _mm256_or_si256(
                    _mm256_and_si256(k, _mm256_set1_epi64x(7)),
                    _mm256_set1_epi64x(i64::from(node << 3)),
                ),
            )
        };
        // Bounds-checked: a wrong `stack_need` panics instead of corrupting anything.
        let out = &mut self.items[self.len..self.len + 8];
        // SAFETY: `out` is a writable `[u64; 8]`: the 64 bytes the two `storeu` write.
        unsafe {
            _mm256_storeu_si256(out.as_mut_ptr().cast(), entry(_mm256_castsi256_si128(keys)));
            _mm256_storeu_si256(
                out.as_mut_ptr().add(4).cast(),
                entry(_mm256_extracti128_si256::<1>(keys)),
            );
        }
        self.len += n;
    }
}

/// The eight `u32` lanes of `v` sorted ascending: a sorting network of 19 comparators in 6
/// layers for eight inputs (Batcher's odd-even merge sort, its first layers reordered; that
/// it sorts is checked by the zero-one principle on all 256 inputs of zeros and ones in the
/// tests), one layer per step: each lane takes the minimum or the maximum of itself and its
/// partner (`vpermd`).
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn sort8(mut v: __m256i) -> __m256i {
    // Per layer: each lane's partner (itself when it has none) and the lanes that keep the
    // minimum (the lower of each pair; -1 = all ones).
    const LAYERS: [([i32; 8], [i32; 8]); 6] = [
        ([2, 3, 0, 1, 6, 7, 4, 5], [-1, -1, 0, 0, -1, -1, 0, 0]),
        ([4, 5, 6, 7, 0, 1, 2, 3], [-1, -1, -1, -1, 0, 0, 0, 0]),
        ([1, 0, 3, 2, 5, 4, 7, 6], [-1, 0, -1, 0, -1, 0, -1, 0]),
        ([0, 1, 4, 5, 2, 3, 6, 7], [0, 0, -1, -1, 0, 0, 0, 0]),
        ([0, 4, 2, 6, 1, 5, 3, 7], [0, -1, 0, -1, 0, 0, 0, 0]),
        ([0, 2, 1, 4, 3, 6, 5, 7], [0, -1, 0, -1, 0, -1, 0, 0]),
    ];
    for (partner, low) in LAYERS {
        let load = |a: &[i32; 8]| {
            // SAFETY: `a` is a readable `[i32; 8]`: exactly the 32 bytes `loadu` reads.
            unsafe { _mm256_loadu_si256(a.as_ptr().cast()) }
        };
        let p = _mm256_permutevar8x32_epi32(v, load(&partner));
        v = _mm256_blendv_epi8(_mm256_max_epu32(v, p), _mm256_min_epu32(v, p), load(&low));
    }
    v
}

/// The rays prepared for the triangle kernel, each on its first leaf. Made only by
/// [`Prepared::new`], an AVX2 function: holding one proves the CPU has AVX2.
struct Prepared {
    ready: u32,
    r4: [MaybeUninit<Ray4>; PACKET],
}

impl Prepared {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new() -> Self {
        Self {
            ready: 0,
            r4: [const { MaybeUninit::uninit() }; PACKET],
        }
    }

    /// Ray `i` prepared for the triangle kernel.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn get(&mut self, rays: &[Ray; PACKET], i: usize) -> &Ray4 {
        self.prepare(rays, 1 << i);
        self.ray(i)
    }

    /// Prepares the rays in `mask` not prepared yet. The leaf loops call it once per leaf,
    /// before testing the leaf's rays: the loop over rays and groups then reads prepared
    /// rays (`ray`) with no preparation path, and no call, inside it.
    #[inline(always)]
    fn prepare(&mut self, rays: &[Ray; PACKET], mask: u32) {
        if mask & !self.ready != 0 {
            // SAFETY: `self` exists, so the CPU has AVX2 (see the type's docs).
            unsafe { self.prepare_new(rays, mask) };
        }
    }

    /// [`Prepared::prepare`] once some ray in `mask` is not prepared.
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    fn prepare_new(&mut self, rays: &[Ray; PACKET], mask: u32) {
        let mut new = mask & !self.ready;
        while new != 0 {
            let i = new.trailing_zeros() as usize;
            new &= new - 1;
            self.r4[i] = MaybeUninit::new(Ray4::from_ray(&rays[i]));
        }
        self.ready |= mask;
    }

    /// The rays in `mask`, each with its prepared ray, lowest first, after preparing those
    /// not prepared yet ([`Prepared::prepare`]): the leaf loops' iteration, with one
    /// check per leaf instead of one per ray ([`Prepared::ray`]).
    #[inline(always)]
    fn each(&mut self, rays: &[Ray; PACKET], mask: u32) -> Each<'_> {
        self.prepare(rays, mask);
        Each {
            r4: &self.r4,
            left: mask & self.ready,
        }
    }

    /// Ray `i`, prepared (by [`Prepared::prepare`]; panics otherwise).
    #[inline(always)]
    fn ray(&self, i: usize) -> &Ray4 {
        assert!(self.ready >> i & 1 == 1, "ray {i} not prepared");
        // SAFETY: bit `i` of `ready` is set only after `r4[i]` was written (`prepare`), and
        // `Ray4` is plain `Copy` data with no drop.
        unsafe { self.r4[i].assume_init_ref() }
    }
}

/// The rays of a mask with their prepared rays ([`Prepared::each`]).
struct Each<'a> {
    r4: &'a [MaybeUninit<Ray4>; PACKET],
    /// The rays still to yield, all prepared.
    left: u32,
}

impl<'a> Iterator for Each<'a> {
    type Item = (usize, &'a Ray4);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        if self.left == 0 {
            return None;
        }
        let i = self.left.trailing_zeros() as usize;
        self.left &= self.left - 1;
        // SAFETY: `left` starts as a subset of `ready` (`Prepared::each`), whose bit `i` is
        // set only after `r4[i]` was written, and the borrow of the `Prepared` keeps it
        // unchanged; `Ray4` is plain `Copy` data with no drop. `i < 16`: `ready` has no bit above
        // 15 (`prepare_new` writes `r4[i]`, bounds-checked, before it sets bit `i`).
        Some((i, unsafe { self.r4.get_unchecked(i).assume_init_ref() }))
    }
}

/// The least number of rays of one direction octant for a packet to be traced as one; the
/// others of the 16 are traced one at a time.
const MIN_TRACED: u32 = 8;

/// Leaves a packet visits before [`Coherence`] may judge it: its first leaves say little,
/// and giving up after a few wastes little.
const WARMUP: u32 = 4;

/// The least mean number of rays entering each leaf the packet visits for packet traversal
/// to go on: below it, per-ray traversal (which visits only each ray's own leaves) is
/// cheaper. From `prism bench rays --packet 16` (mean rays entered per leaf reached, full
/// packet traversal): Sponza interior primary 6.9 (packets 1.7× faster than one ray), bunny
/// primary 2.4 (about even), bunny shadow 0.8, Sponza shadow 0.65 and bunny ×16 shadow
/// 0.08 (packets 1.3× to 5× slower). 1 rather than 2 since packets that give up resume
/// from their stack and their leaf tests got cheaper (inlined, branch-free stack pushes):
/// Sponza shadow packets 11.92 → 12.07 Mrays/s (thread CPU, interleaved, best of three),
/// bunny shadow 5.00 → 5.07, the others unchanged (crate README, "fifth round").
const MIN_ACTIVE: u32 = 1;

/// The running count of the leaves a packet visited and of the rays that entered them.
struct Coherence {
    leaves: u32,
    entered: u32,
}

impl Coherence {
    #[inline(always)]
    fn new() -> Self {
        Self {
            leaves: 0,
            entered: 0,
        }
    }

    /// Records a leaf entered by the rays in `mask`; true when the packet should give up:
    /// past [`WARMUP`] leaves with fewer than [`MIN_ACTIVE`] rays per leaf on average.
    #[inline(always)]
    fn incoherent_after(&mut self, mask: u32) -> bool {
        self.leaves += 1;
        self.entered += mask.count_ones();
        self.leaves >= WARMUP && self.entered < MIN_ACTIVE * self.leaves
    }
}

/// Trees of more nodes than this (2 MiB of nodes, a common L2's size) have the inner nodes
/// a packet or a closest-hit ray enters prefetched ([`prefetch_children`]). Measured (crate
/// README, twelfth round, interleaved best of 5 × 5–8 runs): on the bunny ×16 (44 082 nodes,
/// 11 MiB) camera packets +6.7 %, one-ray diffuse rays +11 %, camera rays +6 %, one-ray
/// shadow rays (any hit) even, so not there; on Sponza (2 933 nodes) and the bunny (2 745),
/// whose nodes stay in the caches, −1.5 to −6 %, so not there either.
pub(crate) const PREFETCH_ABOVE: usize = (2 << 20) / size_of::<Node8>();

/// Prefetches the inner nodes among the children of `node` in `mask` (the lanes the packet
/// enters), all four cache lines of each, as Embree's packet traversal does: a packet
/// visits most children it enters, and the loads of their bounds are the traversal's
/// latency when the nodes are not in the caches.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn prefetch_children(nodes: &[Node8], node: &Node8, mut mask: u32) {
    while mask != 0 {
        let c = node.children[mask.trailing_zeros() as usize];
        mask &= mask - 1;
        if c & LEAF_BIT == 0 {
            let p = std::ptr::from_ref(&nodes[c as usize]).cast::<i8>();
            for line in 0..size_of::<Node8>() / 64 {
                // SAFETY: a prefetch reads nothing and cannot fault; `p + 64·line` is inside
                // the node (bounds-checked index above), so the pointer arithmetic stays in
                // one allocation.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(64 * line)) };
            }
        }
    }
}

/// The largest of `t`, NaNs ignored (−∞ when all are NaN): `fold(−∞, f32::max)`, eight
/// lanes per step. (The scalar fold was 6.6 % of Sponza's camera packets, `perf`: each
/// `f32::max` is a compare, a maximum and a blend, in one dependent chain of 16.)
#[inline]
#[target_feature(enable = "avx2")]
fn max_of(t: &[f32; PACKET]) -> f32 {
    // SAFETY: `t[0..8]` and `t[8..16]` are 8 readable floats each: the 32 bytes `loadu` reads.
    let (lo, hi) = unsafe {
        (
            _mm256_loadu_ps(t.as_ptr()),
            _mm256_loadu_ps(t[8..].as_ptr()),
        )
    };
    // `maxps(x, m)` is `m` where `x` is NaN (the second operand is taken when either is), so
    // the data go first and the running maximum, never NaN, second.
    let m = _mm256_max_ps(hi, _mm256_max_ps(lo, _mm256_set1_ps(f32::NEG_INFINITY)));
    horizontal_max(m)
}

/// The largest of the eight lanes of `m` (none NaN).
#[inline]
#[target_feature(enable = "avx2")]
fn horizontal_max(m: __m256) -> f32 {
    let m = _mm256_max_ps(m, _mm256_permute2f128_ps::<1>(m, m));
    let m = _mm256_max_ps(m, _mm256_shuffle_ps::<0b01_00_11_10>(m, m));
    let m = _mm256_max_ps(m, _mm256_shuffle_ps::<0b10_11_00_01>(m, m));
    _mm256_cvtss_f32(m)
}

/// Sets `t_max[i]` to −∞ for the rays `i` in `occluded` and returns the largest of the
/// result: [`max_of`] after the occlusions, eight rays per step and without a branch per ray.
#[inline]
#[target_feature(enable = "avx2")]
fn retire(t_max: &mut [f32; PACKET], occluded: u32) -> f32 {
    let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    let mut m = _mm256_set1_ps(f32::NEG_INFINITY);
    for (h, half) in t_max.chunks_exact_mut(8).enumerate() {
        let sel = _mm256_set1_epi32((occluded >> (8 * h)) as i32);
        let done = _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(sel, bits), bits));
        // SAFETY: `half` is 8 floats (`chunks_exact_mut`): the 32 bytes `loadu` reads and
        // `storeu` writes.
        let t = unsafe { _mm256_loadu_ps(half.as_ptr()) };
        let t = _mm256_blendv_ps(t, _mm256_set1_ps(f32::NEG_INFINITY), done);
        // SAFETY: as above.
        unsafe { _mm256_storeu_ps(half.as_mut_ptr(), t) };
        // NaNs ignored, as in `max_of`.
        m = _mm256_max_ps(t, m);
    }
    horizontal_max(m)
}

/// The closest hit of each ray of the packet into `best` (all `None` on entry), and the
/// rays (bit `i` for ray `i`) the caller must finish one at a time, each from its `best` so
/// far: all of them when the packet does not suit interval bounds or holds a ray of another
/// octant than the rest (see [`Packet::new`]; `best` is then untouched: unlike shadow rays,
/// rays of scattered directions, such as diffuse bounces, are faster alone than as a partial
/// packet, measured in `crates/prism-bvh/README.md`), the unresolved ones when it turned out
/// incoherent (see [`Coherence`]), none otherwise. The tree's `stack_need` must be below
/// [`crate::kernel8::STACK`].
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn closest(
    nodes: &[Node8],
    groups: &[Tri4],
    rays: &[Ray; PACKET],
    best: &mut [Option<GroupHit>; PACKET],
) -> u32 {
    let all = (1u32 << PACKET) - 1;
    // Only packets whose rays all share one octant (every ray traced).
    // Bound by reference: moving the packet out of the `Option` copied its kilobyte.
    let new = Packet::new(rays);
    let Some((packet, _)) = new.as_ref().filter(|&&(_, traced)| traced == all) else {
        return all;
    };
    let mut t_max: [f32; PACKET] = std::array::from_fn(|i| rays[i].t_max);
    let mut packet_t = max_of(&t_max);
    let (mask, tn) = packet.node_test(&nodes[0], packet_t);
    if mask == 0 {
        return 0;
    }
    let mut prepared = Prepared::new();
    let mut lanes = Lanes::Unmade;
    let mut coherence = Coherence::new();
    let mut stack = Stack::new();
    let prefetch = nodes.len() > PREFETCH_ABOVE;
    // Each ray's closest triangle so far, `4·group + lane`, or −1 (its `t` is `t_max`).
    let mut found = [-1i32; PACKET];
    // The barycentrics of those found in the lanes ([`Rays16`]): the rays of `with_bary`.
    let (mut bary, mut with_bary) = ([[0.0f32; PACKET]; 2], 0u32);
    // The entry to take next without a pop ([`Stack::push_but_next`]).
    let mut next = Some(stack.push_but_next::<false>(0, mask, &tn));
    // The rays left to the caller: all of them once the packet turns out incoherent (every
    // ray may still have nearer hits in the nodes left on the stack), none otherwise.
    let left = 'trace: {
        while let Some((parent, lane)) = next.take().or_else(|| stack.pop_within(packet_t)) {
            let node = &nodes[parent as usize];
            let child = node.children[lane];
            if child & LEAF_BIT == 0 {
                let inner = &nodes[child as usize];
                let (mask, tn) = packet.node_test(inner, packet_t);
                if mask != 0 {
                    if prefetch {
                        prefetch_children(nodes, inner, mask);
                    }
                    next = Some(stack.push_but_next::<false>(child, mask, &tn));
                }
                continue;
            }
            let active = packet.rays_entering(node, lane, &t_max);
            if !packet.one_origin && coherence.incoherent_after(active) {
                break 'trace all;
            }
            if active == 0 {
                continue;
            }
            let (first, count) = decode_leaf(child);
            let (mut alone, mut improved) = (active, false);
            let wide = many_in_half(active);
            if wide != 0
                && let Some(lanes) = lanes.get(&packet.o, &packet.d)
            {
                let leaf = &groups[first as usize..(first + count) as usize];
                let hit = lanes.closest(rays, leaf, first, wide, &mut t_max, &mut found, &mut bary);
                with_bary |= hit;
                (alone, improved) = (active & !wide, hit != 0);
            }
            for (i, r4) in prepared.each(rays, alone) {
                for gi in first..first + count {
                    if let Some((l, t)) = closest_lane_packet(&groups[gi as usize], r4, t_max[i]) {
                        t_max[i] = t;
                        found[i] = (4 * gi + l) as i32;
                        with_bary &= !(1 << i);
                        improved = true;
                    }
                }
            }
            if improved {
                packet_t = max_of(&t_max);
            }
        }
        0
    };
    finish_hits(
        groups,
        rays,
        &prepared,
        &found,
        &t_max,
        (&bary, with_bary),
        best,
    );
    left
}

/// `best[i]` for each ray with a closest triangle `found[i]` (`4·group + lane`, hit at
/// `t[i]`; −1 for none), with its barycentrics: `bary`'s for the rays of `with_bary`, from
/// [`barycentrics`] for the others.
#[inline]
#[target_feature(enable = "avx2")]
fn finish_hits(
    groups: &[Tri4],
    rays: &[Ray; PACKET],
    prepared: &Prepared,
    found: &[i32; PACKET],
    t: &[f32; PACKET],
    (bary, with_bary): (&[[f32; PACKET]; 2], u32),
    best: &mut [Option<GroupHit>; PACKET],
) {
    for (i, &f) in found.iter().enumerate() {
        if f >= 0 {
            let (g, lane) = (f as u32 >> 2, f as u32 & 3);
            let (b1, b2) = if with_bary >> i & 1 == 1 {
                (bary[0][i], bary[1][i])
            } else {
                let [v0, v1, v2] = groups[g as usize].triangle(lane as usize);
                // Found one ray at a time, so prepared.
                barycentrics(&prepared.ray(i).ray, v0, v1, v2)
            };
            debug_assert_eq!(
                {
                    let [v0, v1, v2] = groups[g as usize].triangle(lane as usize);
                    let ray = WatertightRay::new(&rays[i]);
                    crate::triangle::intersect_triangle(&ray, f32::INFINITY, v0, v1, v2)
                        .map(|h| (h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits()))
                },
                Some((t[i].to_bits(), b1.to_bits(), b2.to_bits()))
            );
            best[i] = Some((g, lane, t[i], b1, b2));
        }
    }
}

/// The rays of `active` (bit `i` for ray `i`) in the halves of eight that at least
/// [`MIN_RAY_LANES`] of them enter: the ones a leaf tests with the rays in the lanes
/// ([`Rays16`]); the others are tested one at a time.
#[inline(always)]
fn many_in_half(active: u32) -> u32 {
    let half = |h: u32| {
        let bits = active & 0xFF << (8 * h);
        if bits.count_ones() >= MIN_RAY_LANES {
            bits
        } else {
            0
        }
    };
    half(0) | half(1)
}

/// The fewest rays of a half of eight that a leaf tests in the lanes: four. The lanes test a
/// triangle against eight rays in one step, the one-ray kernel four triangles against one
/// ray, so four rays are the break-even of the step counts. Measured (crate README, eleventh
/// round): at 4, Sponza's camera packets +5.1 % over 8, its shadow packets +3.2 %, the bunny's
/// even, the bunny ×16's camera packets −1.4 to −2.6 %; at 5 the same on Sponza and −2.9 % on
/// the bunny ×16. (Before the lanes' permutation check lost its per-ray table lookups, 3, 4
/// and 6 cost the bunny's camera packets 3.4 %, and closest hit took 8.)
const MIN_RAY_LANES: u32 = 4;

/// The rays of the packet (those with `t_max[i] > −∞`: not yet occluded) that hit a triangle
/// under the entries left on the packet's `stack`, each traced alone from there: the entries
/// cover every part of the tree the packet has not searched yet, so this completes the
/// one-ray answer without searching the nodes the packet already did. Each ray resumes
/// only with the entries its own one-ray box test enters, in the packet's order.
#[inline]
#[target_feature(enable = "avx2")]
fn finish_alone(
    nodes: &[Node8],
    groups: &[Tri4],
    rays: &[Ray; PACKET],
    packet: &Packet,
    stack: &Stack,
    t_max: &[f32; PACKET],
    prepared: &mut Prepared,
) -> u32 {
    let entries = stack.entries();
    let mut children = [0u32; STACK];
    let mut entered = [0u32; STACK];
    let mut left = 0;
    for (j, &e) in entries.iter().enumerate() {
        let (node, lane) = ((e as u32 >> 3) as usize, (e & 7) as usize);
        children[j] = nodes[node].children[lane];
        // Occluded rays have `t_max = −∞` and enter nothing.
        entered[j] = packet.rays_entering(&nodes[node], lane, t_max);
        left |= entered[j];
    }
    let mut occluded = 0;
    let mut mine = [0u32; STACK];
    let fma = crate::kernel8::fma_detected();
    while left != 0 {
        let i = left.trailing_zeros();
        left &= left - 1;
        let mut n = 0;
        for j in 0..entries.len() {
            mine[n] = children[j];
            n += (entered[j] >> i & 1) as usize;
        }
        let r4 = prepared.get(rays, i as usize);
        // `mine[..n]` is a subset of the stack: at most one entry more than `stack_need`.
        let (ray, entries) = (&rays[i as usize], &mine[..n]);
        let hit = if fma {
            // SAFETY: the CPU has AVX2 (this function's own feature) and FMA (detected).
            unsafe { crate::kernel8::any_from_entries_fma(nodes, groups, ray, r4, entries) }
        } else {
            crate::kernel8::any_from_entries(nodes, groups, ray, r4, entries)
        };
        if hit {
            occluded |= 1 << i;
        }
    }
    occluded
}

/// The rays of the packet found to hit something, and the rays the caller must finish one
/// at a time (bit `i` for ray `i`, disjoint): all rays when the packet does not suit interval
/// bounds, the rays of other octants than the packet's otherwise (a packet found incoherent, see [`Coherence`], finishes its rays
/// one at a time itself, from where it stopped: [`finish_alone`]). The tree's `stack_need` must be below [`crate::kernel8::STACK`].
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn any(nodes: &[Node8], groups: &[Tri4], rays: &[Ray; PACKET]) -> (u32, u32) {
    let all = (1u32 << PACKET) - 1;
    let new = Packet::new(rays);
    let Some(&(ref packet, traced)) = new.as_ref() else {
        return (0, all);
    };
    // Rays of other octants enter nothing (`t_max = −∞`): the caller traces them alone.
    let mut t_max: [f32; PACKET] = std::array::from_fn(|i| {
        if traced >> i & 1 == 1 {
            rays[i].t_max
        } else {
            f32::NEG_INFINITY
        }
    });
    let mut occluded = 0u32;
    let mut lanes = Lanes::Unmade;
    let mut packet_t = max_of(&t_max);
    let (mask, tn) = packet.node_test(&nodes[0], packet_t);
    if mask == 0 {
        return (0, all & !traced);
    }
    let mut prepared = Prepared::new();
    let mut coherence = Coherence::new();
    let mut stack = Stack::new();
    let prefetch = nodes.len() > PREFETCH_ABOVE;
    // The entry to take next without a pop ([`Stack::push_but_next`]).
    let mut next = Some(stack.push_but_next::<true>(0, mask, &tn));
    while let Some((parent, lane)) = next.take().or_else(|| stack.pop_within(packet_t)) {
        let node = &nodes[parent as usize];
        let child = node.children[lane];
        if child & LEAF_BIT == 0 {
            // An inner node no unoccluded ray enters (the one-ray box test) is skipped: the
            // shadow packets' scattered origins make the interval test loose, and their
            // rays' paths part. Sponza's shadow packets +2.5 to +4 %, the bunny's +1 to
            // +3 %; for closest hit the same test cost Sponza's camera packets 5 % (crate
            // README, twelfth round).
            if packet.rays_entering(node, lane, &t_max) == 0 {
                continue;
            }
            let inner = &nodes[child as usize];
            let (mask, tn) = packet.node_test(inner, packet_t);
            if mask != 0 {
                if prefetch {
                    prefetch_children(nodes, inner, mask);
                }
                next = Some(stack.push_but_next::<true>(child, mask, &tn));
            }
            continue;
        }
        let active = packet.rays_entering(node, lane, &t_max) & !occluded;
        if !packet.one_origin && coherence.incoherent_after(active) {
            // The leaf in hand first, then the rest of the stack, one ray at a time.
            stack.push(parent, lane as u32, 0.0);
            return (
                occluded | finish_alone(nodes, groups, rays, packet, &stack, &t_max, &mut prepared),
                all & !traced,
            );
        }
        let (first, count) = decode_leaf(child);
        let before = occluded;
        let mut alone = active;
        let wide = many_in_half(active);
        if wide != 0
            && let Some(lanes) = lanes.get(&packet.o, &packet.d)
        {
            let leaf = &groups[first as usize..(first + count) as usize];
            occluded |= lanes.any(rays, leaf, wide, &t_max);
            alone = active & !wide;
        }
        for (i, r4) in prepared.each(rays, alone) {
            if (first..first + count).any(|gi| sse::any_packet(&groups[gi as usize], r4, t_max[i]))
            {
                occluded |= 1 << i;
            }
        }
        if occluded == traced {
            return (traced, all & !traced);
        }
        if occluded != before {
            // Occluded rays are done: they no longer widen the packet's reach.
            packet_t = retire(&mut t_max, occluded);
        }
    }
    (occluded, all & !traced)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raybox::RayBox;
    use crate::{RayQuery, TriangleBvh8};
    use proptest::prelude::{ProptestConfig, prop_assert, prop_assert_eq, proptest};

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        /// Far from the origin (up to 10⁶), with ray origins exactly on, or one ulp off, the
        /// planes of axis-aligned boxes (the faces of small cubes), and rays parallel to an
        /// axis or nearly so: the per-ray leaf test (`rays_entering`) is the one-ray box test
        /// (`RayBox::hit_box`) for every traced ray, lane and node of the tree, and the packet
        /// queries answer as the one-ray queries (same `t`, triangle, barycentrics; same
        /// occlusion), including for the axis-parallel rays, which no packet traces — except
        /// where the triangle test itself reports a hit within rounding of the ray's origin
        /// (`hit_at_its_origin`), which the box tests may reach or not (soaked at 20 000 cases).
        #[test]
        fn box_planes_far_from_zero(seed in proptest::prelude::any::<u64>(), scale in 0i32..7, dirs in 0usize..4) {
            if !std::arch::is_x86_feature_detected!("avx2") {
                return Ok(());
            }
            let mut f = crate::test_rng::unit_floats(seed | 1);
            let c = Vec3::splat(10f32.powi(scale)) * Vec3::new(1.0, -0.7, 0.4);
            // Twelve unit cubes near `c`, on a 3-unit grid (so gaps between them).
            let corners: Vec<Vec3> = (0..12)
                .map(|i| c + Vec3::new((i % 3) as f32 * 3.0, (i / 3 % 2) as f32 * 3.0, (i / 6) as f32 * 3.0))
                .collect();
            let mut tris = Vec::new();
            for &m in &corners {
                let p = |x: f32, y: f32, z: f32| m + Vec3::new(x, y, z);
                for (a, b, cc, d) in [
                    (p(0., 0., 0.), p(1., 0., 0.), p(1., 1., 0.), p(0., 1., 0.)),
                    (p(0., 0., 1.), p(1., 0., 1.), p(1., 1., 1.), p(0., 1., 1.)),
                    (p(0., 0., 0.), p(0., 1., 0.), p(0., 1., 1.), p(0., 0., 1.)),
                    (p(1., 0., 0.), p(1., 1., 0.), p(1., 1., 1.), p(1., 0., 1.)),
                    (p(0., 0., 0.), p(1., 0., 0.), p(1., 0., 1.), p(0., 0., 1.)),
                    (p(0., 1., 0.), p(1., 1., 0.), p(1., 1., 1.), p(0., 1., 1.)),
                ] {
                    tris.push([a, b, cc]);
                    tris.push([a, cc, d]);
                }
            }
            let bvh = TriangleBvh8::new(&tris, &TriangleBvh8::params()).unwrap();
            // Origins on a cube's face plane (exactly, or one ulp either side), elsewhere on the
            // cube; directions toward a common target (shadow-like) or one camera direction
            // with a small spread, with every fourth ray along an axis (a zero component) or
            // with a tiny component.
            let target = c + Vec3::new(4.0 + 8.0 * f(), 4.0 + 8.0 * f(), 4.0 + 8.0 * f());
            let rays: [Ray; PACKET] = std::array::from_fn(|i| {
                let m = corners[(f() * 12.0) as usize % 12];
                let mut o = m + Vec3::new(f(), f(), f());
                let k = i % 3;
                o[k] = m[k] + [0.0, 1.0][i / 3 % 2];
                o[k] = match i % 4 {
                    0 => o[k].next_up(),
                    1 => o[k].next_down(),
                    _ => o[k],
                };
                let mut d = match dirs {
                    0 | 1 => target - o,
                    _ => Vec3::new(0.3, 0.5, 0.8) + 0.1 * Vec3::new(f(), f(), f()),
                };
                if i % 4 == 3 {
                    d[(i / 4) % 3] = if dirs % 2 == 0 { 0.0 } else { 1e-30 };
                }
                let d = d.normalize();
                if dirs == 1 { Ray::segment(o, d, (target - o).length()) } else { Ray::new(o, d) }
            });
            // SAFETY: AVX2 was detected above.
            if let Some((packet, traced)) = unsafe { Packet::new(&rays) } {
                let t_max = rays.map(|r| r.t_max);
                let packet_t = (0..PACKET)
                    .filter(|&i| traced >> i & 1 == 1)
                    .map(|i| t_max[i])
                    .fold(f32::NEG_INFINITY, f32::max);
                for node in bvh.nodes() {
                    // SAFETY: as above.
                    let (mask, tn) = unsafe { packet.node_test(node, packet_t) };
                    for (lane, &lane_entry) in tn.iter().enumerate() {
                        // SAFETY: as above.
                        let got = unsafe { packet.rays_entering(node, lane, &t_max) };
                        let b = node.lane_bounds(lane);
                        for i in (0..PACKET).filter(|&i| traced >> i & 1 == 1) {
                            let entry = RayBox::new(&rays[i])
                                .hit_box(&b.min.to_array(), &b.max.to_array(), t_max[i]);
                            prop_assert_eq!(got >> i & 1 == 1, entry.is_some(), "ray {} lane {}", i, lane);
                            // The interval test is conservative: it enters every box a ray
                            // enters, no later than that ray.
                            if let Some(t) = entry {
                                prop_assert!(mask >> lane & 1 == 1, "ray {} lane {}: interval test missed", i, lane);
                                prop_assert!(lane_entry <= t, "ray {} lane {}: entry {} > {}", i, lane, lane_entry, t);
                            }
                        }
                    }
                }
            }
            let mut hits = [None; PACKET];
            bvh.closest_hit_packet(&rays, &mut hits);
            let occluded = bvh.any_hit_packet(&rays);
            // A ray that starts within rounding of a triangle's plane and leaves it may be
            // given a hit at a tiny `t` by the watertight test (its `t` is not exact: seed
            // 9715570602886460660 gave t = 6.4e-9 for a ray one ulp above a face, moving
            // away), and whether a query reaches that triangle depends on its box test (the
            // FMA form is conservative by a few ulps, the packets' and the subtract form are
            // not). Only there may the answers differ.
            for (i, (ray, got)) in rays.iter().zip(hits).enumerate() {
                let (one, blocked) = (bvh.closest_hit(ray), bvh.any_hit(ray));
                if got != one || (occluded >> i & 1 == 1) != blocked {
                    prop_assert!(
                        hit_at_its_origin(&tris, ray),
                        "ray {}: packet {:?} / {}, one ray {:?} / {}",
                        i, got, occluded >> i & 1 == 1, one, blocked
                    );
                }
            }
        }
    }

    /// Whether the triangle test reports a hit of `ray` closer to its origin than sixteen ulps
    /// of the origin's largest coordinate: a hit within the rounding of the origin itself.
    fn hit_at_its_origin(tris: &[[Vec3; 3]], ray: &Ray) -> bool {
        let prepared = crate::triangle::WatertightRay::new(ray);
        let m = ray.origin.abs().max_element();
        let ulp = f32::from_bits(m.to_bits() + 1) - m;
        tris.iter().any(|t| {
            crate::triangle::intersect_triangle(&prepared, ray.t_max, t[0], t[1], t[2])
                .is_some_and(|h| h.t * ray.dir.length() <= 16.0 * ulp)
        })
    }

    /// `max_of` and `retire` give the scalar `fold(−∞, f32::max)` of the rays' `t_max` (of the
    /// rays not retired), NaNs ignored, on random values with NaN, ±∞ and ±0 among them.
    #[test]
    fn max_of_is_the_scalar_fold() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let special = [
            f32::NAN,
            f32::NEG_INFINITY,
            f32::INFINITY,
            -0.0,
            0.0,
            1.0,
            3.5e-3,
        ];
        let mut seed = 7u32;
        for round in 0..3000 {
            let mut next = || {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                seed
            };
            let t: [f32; PACKET] = std::array::from_fn(|_| match next() % 3 {
                0 => special[next() as usize % special.len()],
                _ => (next() >> 8) as f32 * 1e-2,
            });
            // All NaN, once.
            let t = if round == 0 { [f32::NAN; PACKET] } else { t };
            let want = t.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            // SAFETY: AVX2 was detected above.
            let got = unsafe { max_of(&t) };
            // Equal as numbers (`f32::max` may return either zero of ±0).
            assert!(got == want && !got.is_nan(), "{t:?}: {got} != {want}");
            let occluded = next() & 0xFFFF;
            let mut retired = t;
            // SAFETY: as above.
            let got = unsafe { retire(&mut retired, occluded) };
            let kept = (0..PACKET)
                .filter(|&i| occluded >> i & 1 == 0)
                .map(|i| t[i]);
            let want = kept.fold(f32::NEG_INFINITY, f32::max);
            assert!(
                got == want && !got.is_nan(),
                "{t:?} {occluded:#x}: {got} != {want}"
            );
        }
    }

    /// `sort8` sorts every input of zeros and ones (so, by the zero-one principle, every
    /// input), `push_sorted` pushes the order of sorting the keys (the scalar reference), and
    /// `push_but_next` leaves the same stack less its top, which it returns.
    #[test]
    fn sorted_push_is_the_sorted_order() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        for bits in 0u32..256 {
            let v: [u32; 8] = std::array::from_fn(|i| bits >> i & 1);
            let mut want = v;
            want.sort_unstable();
            let mut got = [0u32; 8];
            // SAFETY: AVX2 was detected above; `v` and `got` are 32 bytes each.
            unsafe {
                let s = sort8(_mm256_loadu_si256(v.as_ptr().cast()));
                _mm256_storeu_si256(got.as_mut_ptr().cast(), s);
            }
            assert_eq!(got, want, "{bits:#010b}");
        }
        let mut seed = 99u32;
        for round in 0..2000 {
            let mut next = || {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                seed
            };
            // Distances with ties (after rounding off the low three bits) and zeros.
            let tn: [f32; 8] = std::array::from_fn(|_| match next() % 4 {
                0 => 0.0,
                1 => 1.5,
                _ => (next() >> 8) as f32 * 1e-3,
            });
            let mask = next() & 0xFF | 1 << (round % 8);
            let node = next() % 5000;
            let mut keys: Vec<u32> = (0..8)
                .filter(|&l| mask >> l & 1 == 1)
                .map(|l| (tn[l as usize].to_bits() & !7) | l)
                .collect();
            keys.sort_unstable();
            let entry = |k: u32| u64::from(k & !7) << 32 | u64::from(node << 3 | (k & 7));
            let near_first: Vec<u64> = keys.iter().map(|&k| entry(k)).collect();
            let far_first: Vec<u64> = keys.iter().rev().map(|&k| entry(k)).collect();
            for (far, want) in [(true, &near_first), (false, &far_first)] {
                let mut stack = Stack::new();
                stack.push(7, 1, 0.0);
                // SAFETY: AVX2 was detected above.
                unsafe {
                    if far {
                        stack.push_sorted::<true>(node, mask, &tn);
                    } else {
                        stack.push_sorted::<false>(node, mask, &tn);
                    }
                }
                assert_eq!(stack.entries()[0], u64::from(7u32 << 3 | 1));
                assert_eq!(&stack.entries()[1..], &want[..], "mask {mask:#x} {tn:?}");
                // `push_but_next`: the same stack less its top, and the top as the next entry.
                let mut short = Stack::new();
                short.push(7, 1, 0.0);
                // SAFETY: AVX2 was detected above.
                let next = unsafe {
                    if far {
                        short.push_but_next::<true>(node, mask, &tn)
                    } else {
                        short.push_but_next::<false>(node, mask, &tn)
                    }
                };
                let top = want[want.len() - 1] as u32;
                assert_eq!(
                    next,
                    (top >> 3, (top & 7) as usize),
                    "mask {mask:#x} {tn:?}"
                );
                assert_eq!(
                    short.entries(),
                    &stack.entries()[..stack.entries().len() - 1]
                );
            }
        }
    }

    /// A coherent camera tile takes the packet path (and a mixed one does not); the hits are
    /// the one-ray kernel's.
    #[test]
    fn coherent_tiles_take_the_packet_path() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let grid: Vec<[Vec3; 3]> = (0..64)
            .flat_map(|i| {
                let (x, y) = ((i % 8) as f32, (i / 8) as f32);
                let p = |dx: f32, dy: f32| Vec3::new(x + dx, y + dy, -(x * 0.1));
                [
                    [p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)],
                    [p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)],
                ]
            })
            .collect();
        let bvh = TriangleBvh8::new(&grid, &TriangleBvh8::params()).unwrap();
        let eye = Vec3::new(4.0, 4.0, 10.0);
        let tile: [Ray; PACKET] = std::array::from_fn(|i| {
            let (x, y) = ((i % 4) as f32, (i / 4) as f32);
            Ray::new(
                eye,
                Vec3::new(0.1 + 0.05 * x, 0.1 + 0.05 * y, -1.0).normalize(),
            )
        });
        // SAFETY: AVX2 was detected above.
        let mut got = [None; PACKET];
        assert_eq!(
            unsafe { closest(bvh.nodes(), bvh.groups(), &tile, &mut got) },
            0,
            "a packet to the end"
        );
        for (ray, g) in tile.iter().zip(got) {
            let want = bvh.closest_hit(ray).expect("the grid is hit");
            assert_eq!(g.map(|g| g.2.to_bits()), Some(want.t.to_bits()));
        }
        // SAFETY: as above.
        assert_eq!(
            unsafe { any(bvh.nodes(), bvh.groups(), &tile) },
            (0xFFFF, 0)
        );
        let mut mixed = tile;
        mixed[3].dir.x = -mixed[3].dir.x;
        // Closest hit: one ray of another octant leaves the whole packet to the caller.
        let mut got = [None; PACKET];
        // SAFETY: as above.
        assert_eq!(
            unsafe { closest(bvh.nodes(), bvh.groups(), &mixed, &mut got) },
            0xFFFF
        );
        assert!(got.iter().all(Option::is_none));
        // Any hit: that ray is left to the caller; the other 15 are traced.
        // SAFETY: as above.
        assert_eq!(
            unsafe { any(bvh.nodes(), bvh.groups(), &mixed) },
            (0xFFFF & !(1 << 3), 1 << 3)
        );
        // Fewer than `MIN_TRACED` rays of one octant: none traced as a packet.
        // (Four rays in each of four octants.)
        mixed[3].dir.x = -mixed[3].dir.x;
        for r in &mut mixed[..8] {
            r.dir.y = -r.dir.y;
        }
        for r in &mut mixed[4..12] {
            r.dir.x = -r.dir.x;
        }
        // SAFETY: as above.
        assert_eq!(
            unsafe { closest(bvh.nodes(), bvh.groups(), &mixed, &mut got) },
            0xFFFF
        );
    }

    /// Camera tiles over a wall of large triangles (leaves entered by whole halves of eight)
    /// and over a fine grid (leaves entered by a few rays, the two kinds of leaves mixed in
    /// one packet): the first take the ray-parallel leaves ([`crate::ray_lanes`]) throughout,
    /// and both answer as one ray at a time — the same triangle, `t` and barycentrics bit for
    /// bit, the same occlusion.
    #[test]
    fn leaves_in_the_lanes_answer_as_one_ray() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let cells = |n: usize, size: f32| -> Vec<[Vec3; 3]> {
            (0..n * n)
                .flat_map(|i| {
                    let (x, y) = ((i % n) as f32 * size, (i / n) as f32 * size);
                    let p = |dx: f32, dy: f32| Vec3::new(x + dx, y + dy, -0.01 * (x + 2.0 * y));
                    [
                        [p(0.0, 0.0), p(size, 0.0), p(size, size)],
                        [p(0.0, 0.0), p(size, size), p(0.0, size)],
                    ]
                })
                .collect()
        };
        let mut f = crate::test_rng::unit_floats(11);
        for (tris, spread, min_lanes) in [(cells(6, 2.0), 0.004, 300), (cells(48, 0.25), 0.02, 0)] {
            let bvh = TriangleBvh8::new(&tris, &TriangleBvh8::params()).unwrap();
            crate::ray_lanes::LEAVES_IN_LANES.with(|c| c.set(0));
            for _ in 0..200 {
                let eye = Vec3::new(6.0, 6.0, 10.0) + Vec3::new(f() - 0.5, f() - 0.5, f());
                let (cx, cy) = (f() - 0.5, f() - 0.5);
                let tile: [Ray; PACKET] = std::array::from_fn(|i| {
                    let (x, y) = ((i % 4) as f32, (i / 4) as f32);
                    let mut r = Ray::new(
                        eye,
                        Vec3::new(cx + spread * x, cy + spread * y, -1.0).normalize(),
                    );
                    r.t_max = if i == 6 { 5.0 } else { f32::INFINITY };
                    r
                });
                let mut got = [None; PACKET];
                bvh.closest_hit_packet(&tile, &mut got);
                let bits = |h: Option<crate::Hit>| {
                    h.map(|h| (h.prim, h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits()))
                };
                for (ray, g) in tile.iter().zip(got) {
                    assert_eq!(bits(g), bits(bvh.closest_hit(ray)));
                }
                let occluded = bvh.any_hit_packet(&tile);
                for (i, ray) in tile.iter().enumerate() {
                    assert_eq!(occluded >> i & 1 == 1, bvh.any_hit(ray), "ray {i}");
                }
            }
            let leaves = crate::ray_lanes::LEAVES_IN_LANES.with(|c| c.get());
            assert!(leaves >= min_lanes, "{leaves} leaves in the lanes");
        }
    }

    /// Shadow rays from scattered points of a fine grid toward one light (all directions of
    /// one sign per axis, so interval bounds apply): the packet reaches many leaves each
    /// entered by one ray, gives up, and the packet queries still answer as one ray would.
    #[test]
    fn scattered_shadow_packets_give_up() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        // Two layers of small triangles: 64 × 64 cells at z = 0 and z = 1 (the upper with
        // holes), so rays from the lower layer up to the light are sometimes occluded.
        let n = 64;
        let grid: Vec<[Vec3; 3]> = (0..n * n)
            .flat_map(|i| {
                let (x, y) = ((i % n) as f32, (i / n) as f32);
                let p = |dx: f32, dy: f32, z: f32| Vec3::new(x + dx, y + dy, z);
                let mut tris = vec![[p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(1.0, 1.0, 0.0)]];
                if i % 3 != 0 {
                    tris.push([p(0.0, 0.0, 1.0), p(1.0, 0.0, 1.0), p(1.0, 1.0, 1.0)]);
                }
                tris
            })
            .collect();
        let bvh = TriangleBvh8::new(&grid, &TriangleBvh8::params()).unwrap();
        let light = Vec3::new(80.0, 80.0, 40.0);
        // Origins just above the lower layer, spread over the whole grid.
        let mut seed = 12345u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32 * (n as f32 - 1.0)
        };
        let rays: [Ray; PACKET] = std::array::from_fn(|_| {
            let o = Vec3::new(next(), next(), 0.01);
            Ray::segment(o, (light - o).normalize(), (light - o).length())
        });
        let mut got = [None; PACKET];
        // SAFETY: AVX2 was detected above.
        let left = unsafe { closest(bvh.nodes(), bvh.groups(), &rays, &mut got) };
        assert_ne!(left, 0, "a scattered packet gives up");
        // SAFETY: as above.
        let (in_packet, left) = unsafe { any(bvh.nodes(), bvh.groups(), &rays) };
        assert_eq!(left, 0, "shadow packets finish their rays themselves");
        let mut hits = [None; PACKET];
        bvh.closest_hit_packet(&rays, &mut hits);
        let occluded = bvh.any_hit_packet(&rays);
        let mut blocked = 0;
        for (i, (ray, hit)) in rays.iter().zip(hits).enumerate() {
            let want = bvh.closest_hit(ray);
            assert_eq!(hit.map(|h| h.t.to_bits()), want.map(|h| h.t.to_bits()));
            assert_eq!(occluded >> i & 1 == 1, bvh.any_hit(ray), "ray {i}");
            assert_eq!(in_packet >> i & 1 == 1, bvh.any_hit(ray), "ray {i}");
            blocked += usize::from(want.is_some());
        }
        assert!(
            0 < blocked && blocked < PACKET,
            "{blocked} of the rays occluded"
        );
    }

    /// `finish_alone` over the root's lanes (the whole tree left to search) answers each ray
    /// as the one-ray query, and traces no ray already occluded.
    #[test]
    fn finishing_alone_from_the_stack_is_the_one_ray_answer() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let n = 32;
        let grid: Vec<[Vec3; 3]> = (0..n * n)
            .filter(|i| i % 3 != 0)
            .map(|i| {
                let (x, y) = ((i % n) as f32, (i / n) as f32);
                let p = |dx: f32, dy: f32| Vec3::new(x + dx, y + dy, 1.0 + 0.01 * x);
                [p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)]
            })
            .collect();
        let bvh = TriangleBvh8::new(&grid, &TriangleBvh8::params()).unwrap();
        let light = Vec3::new(40.0, 36.0, 30.0);
        let rays: [Ray; PACKET] = std::array::from_fn(|i| {
            let o = Vec3::new(1.3 + 1.9 * i as f32, 30.0 - 1.7 * i as f32, 0.0);
            Ray::segment(o, (light - o).normalize(), (light - o).length())
        });
        // SAFETY: AVX2 was detected above.
        let (packet, _) = unsafe { Packet::new(&rays) }.expect("one octant");
        let t_max = rays.map(|r| r.t_max);
        let mut stack = Stack::new();
        let root = &bvh.nodes()[0];
        for lane in (0..8).filter(|&l| root.children[l] != u32::MAX) {
            stack.push(0, lane as u32, 0.0);
        }
        // SAFETY: as above.
        let mut prepared = unsafe { Prepared::new() };
        // SAFETY: as above.
        let got = unsafe {
            finish_alone(
                bvh.nodes(),
                bvh.groups(),
                &rays,
                &packet,
                &stack,
                &t_max,
                &mut prepared,
            )
        };
        let want: u32 = (0..PACKET)
            .map(|i| u32::from(bvh.any_hit(&rays[i])) << i)
            .sum();
        assert!(want != 0 && want != 0xFFFF, "some rays occluded: {want:#x}");
        assert_eq!(got, want);
        // Occluded rays (t_max = −∞) are not traced again.
        let done = t_max.map(|_| f32::NEG_INFINITY);
        // SAFETY: as above.
        let none = unsafe {
            finish_alone(
                bvh.nodes(),
                bvh.groups(),
                &rays,
                &packet,
                &stack,
                &done,
                &mut prepared,
            )
        };
        assert_eq!(none, 0);
    }
}
