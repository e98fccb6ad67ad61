//! The AVX2 single-ray kernels of [`crate::TriangleBvh8`]: one function per query, with the
//! node test, the child ordering and the stack in one loop (no closure, no stack trait).
//!
//! What makes them fast (measured, see the crate README's "Performance"):
//! - **Root early-out.** A ray is first prepared for the box test only (origin and `1/dir`,
//!   one vector division) and tested against the root's eight boxes; the watertight shear and
//!   permutation ([`Ray4::from_ray`]), the stack and the traversal loop are reached only by
//!   rays that enter some root box (for [`closest_fma`] in the same function, which shares
//!   the root test's division with the FMA box ray; [`closest`] and the any-hit queries
//!   call a separate loop function). Primary rays that miss the mesh —
//!   most of them in a typical frame — cost one division and one node test. The FMA any-hit
//!   query ([`any_fma`]) is the exception: its rays (shadow rays, from a point on the mesh)
//!   nearly all enter the root, so it prepares the FMA box ray first and tests the root with
//!   it (one division per ray instead of two).
//! - **A flat stack.** Entries are one `u64` (the entry distance's bits above the child
//!   reference) in an uninitialised array indexed by a masked counter: no capacity branch, no
//!   `Option`, one store per push and one load per pop.
//! - **Ordering by branches where they predict, by a network where they do not.** Closest
//!   hit continues with the nearer of two hit children by a branch (coherent rays predict
//!   it, so the next node's loads need not wait for the distances) and pushes four or more
//!   through a sorting network, all entries in two stores ([`Stack::push_sorted`]); three,
//!   and the root's children, keep the insertion sort (measured in the crate README, "Issue 3,
//!   sixth round").
//! - **No per-hit extraction.** A triangle group reports only whether, and in which lane, it
//!   beats the current closest `t` (horizontal minimum in registers); the winner's
//!   barycentrics are computed once, at the end, from the ray as already prepared and the
//!   edge functions alone ([`crate::triangle::barycentrics`]: the scalar kernel's operations,
//!   which are the SIMD kernel's, bit for bit; see [`crate::tri4`]).
//!
//! - **The FMA box test** ([`closest_fma`], [`any_fma`], [`any_from_entries_fma`], on CPUs
//!   with FMA3): below the root,
//!   each slab is one fused `bound·inv − q` with the origin term `q` rounded outwards per ray
//!   ([`FmaRay`]; the proof that it is conservative is in [`crate::raybox`]), instead of the
//!   subtraction and multiplication of `(bound − origin)·inv`. Rays with a zero, tiny or huge
//!   direction component keep the subtract form.
//!
//! Both kernels answer exactly as the portable traversal in [`crate::wide`] does: same
//! triangle kernel, same pop-time cull, and a box test that never culls a box the exact ray
//! enters (the subtract form is the portable test's arithmetic, bit for bit, so it visits the
//! same nodes; the FMA form may visit a few more); the tests compare them with brute force,
//! hit for hit.

use std::arch::x86_64::*;
use std::mem::MaybeUninit;

use prism_math::Ray;

use crate::packet8::sort8;
use crate::raybox::{FAR_ULPS, FMA_ABS, FMA_REL, INLINE_STACK, ROBUST_FAR};
use crate::tally::GroupTally;
use crate::tri4::Tri4;
use crate::tri4::sse::{self, Ray4, closest_lane, closest_lane_fma};
use crate::triangle::{WatertightRay, barycentrics};
use crate::wide::{LEAF_BIT, Node8, decode_leaf, farthest_lane, sort_keys};

/// Capacity of the kernels' stack. The callers guarantee `stack_need < STACK` (the deepest
/// path's pushes, computed at build); a masked index keeps even a wrong bound in the array.
pub(crate) const STACK: usize = INLINE_STACK;
const _: () = assert!(STACK.is_power_of_two());

/// The closest triangle found: `(group, lane, t, b1, b2)`.
pub(crate) type GroupHit = (u32, u32, f32, f32, f32);

/// The eight lanes of a node test's keys, as an array to index.
#[inline(always)]
fn lanes(keys: __m256) -> [f32; 8] {
    // SAFETY: `__m256` and `[f32; 8]` are both 32 bytes of plain data; every bit pattern is
    // a valid `f32`.
    unsafe { std::mem::transmute::<__m256, [f32; 8]>(keys) }
}

/// The traversal stack: `(distance bits << 32) | child reference` per entry.
struct Stack {
    len: usize,
    /// `STACK` slots for the masked one-entry pushes, and 8 more for the eight-entry stores
    /// of [`Stack::push_sorted`] (from any `len` up to `STACK`).
    items: [MaybeUninit<u64>; STACK + 8],
}

impl Stack {
    /// The empty stack. An AVX2 function, and the only way to make a `Stack`: holding one
    /// proves that the CPU has AVX2 (for [`Stack::push_sorted`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new() -> Self {
        Self {
            len: 0,
            items: [const { MaybeUninit::uninit() }; STACK + 8],
        }
    }

    #[inline(always)]
    fn push(&mut self, child: u32, dist: f32) {
        self.items[self.len & (STACK - 1)] =
            MaybeUninit::new(u64::from(dist.to_bits()) << 32 | u64::from(child));
        self.len += 1;
    }

    /// Pushes the lanes of `node` in `mask` (three or more) far first and returns the nearest
    /// lane's child: the order of sorting the keys `(distance bits & !7) | lane` ascending
    /// (non-negative floats order like their bits; rounding the distance down keeps the
    /// pop-time cull conservative), as the scalar insertion sort of [`order`] did. Branch-free:
    /// the eight keys (`u32::MAX` for the lanes not in `mask`, which sort last) go through the
    /// packets' sorting network ([`sort8`]), the first `n = popcount(mask)` are reversed, and
    /// all eight entries are stored, of which the first `n − 1` count (the last of them is the
    /// nearest, returned instead).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn push_sorted(&mut self, node: &Node8, mask: u32, tn: __m256) -> u32 {
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let hit = _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(mask as i32), bits), bits);
        let d = _mm256_castps_si256(tn);
        let keys = _mm256_or_si256(_mm256_and_si256(d, _mm256_set1_epi32(!7)), lanes);
        let keys = _mm256_blendv_epi8(_mm256_set1_epi32(-1), keys, hit);
        // The nearest lane from the smallest key (in-lane shuffles, not the sort: the next
        // node's address waits on it, the sorted entries only on the stores).
        let m = _mm256_min_epu32(keys, _mm256_shuffle_epi32::<0b01_00_11_10>(keys));
        let m = _mm256_min_epu32(m, _mm256_shuffle_epi32::<0b10_11_00_01>(m));
        let m = _mm_min_epu32(_mm256_castsi256_si128(m), _mm256_extracti128_si256::<1>(m));
        let nearest = _mm_cvtsi128_si32(m) as u32 & 7;
        let keys = sort8(keys);
        let n = mask.count_ones() as usize;
        // Far first: the first `n` keys reversed.
        let rev = _mm256_and_si256(
            _mm256_sub_epi32(_mm256_set1_epi32(n as i32 - 1), lanes),
            _mm256_set1_epi32(7),
        );
        let keys = _mm256_permutevar8x32_epi32(keys, rev);
        // SAFETY: `children` is a readable `[u32; 8]`: exactly the 32 bytes `loadu` reads.
        let children = unsafe { _mm256_loadu_si256(node.children.as_ptr().cast()) };
        let child =
            _mm256_permutevar8x32_epi32(children, _mm256_and_si256(keys, _mm256_set1_epi32(7)));
        let dist = _mm256_and_si256(keys, _mm256_set1_epi32(!7));
        // Entries `dist << 32 | child`, as `push` makes them: the 32-bit interleave works
        // within each 128-bit half (entries 0, 1, 4, 5 and 2, 3, 6, 7).
        let (lo, hi) = (
            _mm256_unpacklo_epi32(child, dist),
            _mm256_unpackhi_epi32(child, dist),
        );
        let first = _mm256_permute2x128_si256::<0x20>(lo, hi);
        let second = _mm256_permute2x128_si256::<0x31>(lo, hi);
        // Bounds-checked: a wrong `stack_need` (`len > STACK`) panics here.
        let out = &mut self.items[self.len..self.len + 8];
        // SAFETY: `out` is a writable `[MaybeUninit<u64>; 8]`: the 64 bytes the two `storeu`
        // write.
        unsafe {
            _mm256_storeu_si256(out.as_mut_ptr().cast(), first);
            _mm256_storeu_si256(out.as_mut_ptr().add(4).cast(), second);
        }
        self.len += n - 1;
        node.children[nearest as usize]
    }

    /// Pops the entries until one is entered no later than `t_max` (widened); `None` when
    /// the stack runs empty.
    #[inline(always)]
    fn pop_within(&mut self, t_max: f32) -> Option<u32> {
        let limit = t_max * ROBUST_FAR;
        while self.len != 0 {
            self.len -= 1;
            // SAFETY: slot `len & (STACK - 1)` has been written. Position `len` was made by a
            // push: `push` writes slot `position & (STACK - 1)`; `push_sorted` writes the
            // positions `l..l + 8` to slots `l..l + 8` (`l ≤ STACK`, else it panics), which
            // is slot `position & (STACK - 1)` for a position below `STACK`; a position
            // `p ≥ STACK` (only with a wrong `stack_need`) reads slot `p − STACK < 8`, written
            // when position `p − STACK`, below it, was made. `u64` has no invalid bit patterns
            // or drop.
            let e = unsafe { self.items[self.len & (STACK - 1)].assume_init() };
            if f32::from_bits((e >> 32) as u32) <= limit {
                return Some(e as u32);
            }
        }
        None
    }
}

/// The ray prepared for the 8-wide box test.
#[derive(Clone, Copy)]
struct BoxRay {
    o: [__m256; 3],
    inv: [__m256; 3],
    /// Where the near and far planes' rows are ([`Rows`]).
    rows: Rows,
}

impl BoxRay {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(ray: &Ray) -> Self {
        Self::from_inv(ray, inv_dir(ray))
    }

    /// The box ray of `ray` with `inv = inv_dir(ray)` (computed once when the FMA form
    /// needs it too).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn from_inv(ray: &Ray, inv: __m128) -> Self {
        let mut inv_l = [0.0f32; 4];
        // SAFETY: `inv_l` is a writable `[f32; 4]`, exactly the 16 bytes `storeu` writes.
        unsafe { _mm_storeu_ps(inv_l.as_mut_ptr(), inv) };
        Self {
            o: [
                _mm256_set1_ps(ray.origin.x),
                _mm256_set1_ps(ray.origin.y),
                _mm256_set1_ps(ray.origin.z),
            ],
            inv: [
                _mm256_set1_ps(inv_l[0]),
                _mm256_set1_ps(inv_l[1]),
                _mm256_set1_ps(inv_l[2]),
            ],
            rows: Rows::new(ray),
        }
    }
}

/// `(1/dx, 1/dy, 1/dz, 1)`: the IEEE quotients, as `RayBox::new`'s scalar `1.0 / d` (zero
/// components give ±∞), in one division; what [`BoxRay`] and [`FmaRay`] share.
#[inline]
#[target_feature(enable = "avx2")]
fn inv_dir(ray: &Ray) -> __m128 {
    _mm_div_ps(
        _mm_set1_ps(1.0),
        _mm_setr_ps(ray.dir.x, ray.dir.y, ray.dir.z, 1.0),
    )
}

/// Per axis, where a node's bounds row of the near plane (`min` row, or `max` for a direction
/// whose sign bit is set, `−0` included) and of the far plane start, as byte offsets into the
/// node's bounds (`32 × row`): the octant order of the slab test. Kept as byte offsets, not
/// row indices, so that the node test adds them to the node's address as they are (no shift
/// per node, and a plain `base + index` address; offsets in floats, scaled by 4 in the
/// address, measured 1 % slower on Sponza diffuse). Only [`Rows::new`] and
/// [`Rows::from_signs`] make them, so every offset is `32·r` for a row `r < 6`: the 32 bytes
/// at it lie inside `Node8::bounds` (what [`Rows::row`] relies on).
#[derive(Clone, Copy)]
struct Rows {
    near: [usize; 3],
    far: [usize; 3],
}

impl Rows {
    /// The rows of `ray`'s octant.
    #[inline(always)]
    fn new(ray: &Ray) -> Self {
        let neg = [ray.dir.x, ray.dir.y, ray.dir.z].map(|d| usize::from(d.is_sign_negative()));
        Self {
            near: [32 * neg[0], 32 * (2 + neg[1]), 32 * (4 + neg[2])],
            far: [32 * (1 - neg[0]), 32 * (3 - neg[1]), 32 * (5 - neg[2])],
        }
    }

    /// [`Rows::new`] from the direction's sign bits (bit `k` for axis `k`, as `movmskps`
    /// gives them; higher bits ignored).
    #[inline(always)]
    fn from_signs(signs: u32) -> Self {
        let neg = [0, 1, 2].map(|k| 32 * (signs as usize >> k & 1));
        Self {
            near: [neg[0], 64 + neg[1], 128 + neg[2]],
            far: [neg[0] ^ 32, (64 + neg[1]) ^ 32, (128 + neg[2]) ^ 32],
        }
    }

    /// The eight floats of `node`'s bounds row at the byte offset `off` (one of a `Rows`'),
    /// loaded.
    #[inline(always)]
    fn row(node: &Node8, off: usize) -> __m256 {
        debug_assert!(off.is_multiple_of(32) && off < 192);
        // SAFETY: `off` is one of a `Rows`' offsets, `32·r` for a row `r < 6` (`Rows::new`,
        // `Rows::from_signs`), so the 32 bytes `loadu` reads, bytes `off..off + 32` of the
        // `[[f32; 8]; 6]` (192 bytes), are row `r`, inside `node.bounds` (and readable, since
        // `node` is a reference). The caller is an AVX function (the node-test macros are
        // expanded only there).
        unsafe { _mm256_loadu_ps(node.bounds.as_ptr().cast::<u8>().add(off).cast::<f32>()) }
    }
}

/// Whether this CPU has FMA3, for the FMA box test ([`FmaRay`]); every caller also checks
/// AVX2.
pub(crate) fn fma_detected() -> bool {
    std::arch::is_x86_feature_detected!("fma")
}

/// The ray prepared for the FMA box test (`bound·inv − q` in one rounding; the proof that it
/// is conservative is in [`crate::raybox`]'s module docs, "The FMA form").
#[derive(Clone, Copy)]
struct FmaRay {
    inv: [__m256; 3],
    /// Per axis, `q_near ≥ origin·inv` and `q_far ≤ origin·inv` (exact products).
    q_near: [__m256; 3],
    q_far: [__m256; 3],
    /// Where the near and far planes' rows are ([`Rows`]).
    rows: Rows,
}

impl FmaRay {
    /// The prepared ray, or `None` when the FMA form does not apply: some `1/d` is not a
    /// normal number (a zero, tiny or huge direction component) or some `q` overflows. Those
    /// rays take the subtract form ([`BoxRay`]).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn new(ray: &Ray) -> Option<Self> {
        Self::from_inv(ray, inv_dir(ray))
    }

    /// [`FmaRay::new`] with `inv = inv_dir(ray)` (the division [`BoxRay::from_inv`] made).
    /// Its own rows, not the box ray's (the same offsets): handed the box ray's, LLVM kept
    /// them in the form the root test used and reloaded four of them from the stack at every
    /// node test (bunny diffuse +1 % instructions).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn from_inv(ray: &Ray, inv: __m128) -> Option<Self> {
        let d = _mm_setr_ps(ray.dir.x, ray.dir.y, ray.dir.z, 1.0);
        let o = _mm_setr_ps(ray.origin.x, ray.origin.y, ray.origin.z, 0.0);
        let abs = |v: __m128| _mm_andnot_ps(_mm_set1_ps(-0.0), v);
        let p = _mm_mul_ps(o, inv);
        // `e = |p|·FMA_REL + FMA_ABS`, `q = p ± e`: the operations of `raybox::fma_terms`.
        let e = _mm_add_ps(
            _mm_mul_ps(abs(p), _mm_set1_ps(FMA_REL)),
            _mm_set1_ps(FMA_ABS),
        );
        let (q_near, q_far) = (_mm_add_ps(p, e), _mm_sub_ps(p, e));
        // `|inv| ≥ MIN_POSITIVE` and `|inv|, |q_near|, |q_far| ≤ MAX`, where a NaN fails: the
        // largest of the three magnitudes by `max_ps`, which returns its second operand when
        // one is NaN, so a NaN `q_far` (from `p = +∞`) reaches the comparison; a NaN `q_near`
        // (from `p = −∞`) comes with `q_far = −∞`, which fails it; a NaN `inv` fails the
        // first comparison. The same rays are declined as by four separate comparisons.
        let big = _mm_max_ps(abs(inv), _mm_max_ps(abs(q_near), abs(q_far)));
        let ok = _mm_and_ps(
            _mm_cmp_ps::<_CMP_GE_OQ>(abs(inv), _mm_set1_ps(f32::MIN_POSITIVE)),
            _mm_cmp_ps::<_CMP_LE_OQ>(big, _mm_set1_ps(f32::MAX)),
        );
        if _mm_movemask_ps(ok) & 7 != 7 {
            return None;
        }
        let mut a = [[0.0f32; 4]; 3];
        for (out, v) in a.iter_mut().zip([inv, q_near, q_far]) {
            // SAFETY: `out` is a writable `[f32; 4]`, exactly the 16 bytes `storeu` writes.
            unsafe { _mm_storeu_ps(out.as_mut_ptr(), v) };
        }
        let [inv, q_near, q_far] = [0, 1, 2].map(|i| {
            [
                _mm256_set1_ps(a[i][0]),
                _mm256_set1_ps(a[i][1]),
                _mm256_set1_ps(a[i][2]),
            ]
        });
        Some(Self {
            inv,
            q_near,
            q_far,
            rows: Rows::from_signs(_mm_movemask_ps(d) as u32),
        })
    }
}

/// Folds the six slab distances of a node (`$near(row, axis)`, `$far(row, axis)`, each given
/// its bounds row, loaded) into the hit mask and the eight lanes' keys `$key(t0, t1)` of their
/// entry and exit distances: in floating point for the subtract form (first rule), on the
/// distances' bits for the FMA form (`@bits`, see below).
macro_rules! fold_slabs {
    ($br:expr, $node:expr, $t_max:expr, $near:expr, $far:expr, $key:expr) => {{
        // `max_ps`/`min_ps` return their second operand when one is NaN (a ray lying in a
        // slab's plane, subtract form only): the accumulator goes second, so NaN distances
        // are ignored, exactly as in `wide::traverse_scalar`.
        let (t0, t1) = fold_slabs!(
            @fold $br, $node, $near, $far, _mm256_max_ps, _mm256_min_ps,
            _mm256_setzero_ps(), _mm256_set1_ps($t_max)
        );
        let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(t0, _mm256_mul_ps(t1, _mm256_set1_ps(ROBUST_FAR)));
        (_mm256_movemask_ps(hit) as u32, ($key)(t0, t1))
    }};
    // The FMA form's fold on the distances' bits as signed integers (Embree's `vpmaxsd`
    // folding; the far distance widened by `FAR_ULPS` in the same domain; see
    // `crate::raybox`, "The fold on the bits"): no floating-point operation after the FMAs.
    // Its slab distances are never NaN. The keys are the floating-point fold's, bit for bit,
    // for every lane that test keeps.
    (@bits $br:expr, $node:expr, $t_max:expr, $near:expr, $far:expr, $key:expr) => {{
        let bits = |v: __m256| _mm256_castps_si256(v);
        let (near, far) = (&$near, &$far);
        let (t0, t1) = fold_slabs!(
            @fold $br, $node, |v, k| bits(near(v, k)), |v, k| bits(far(v, k)),
            _mm256_max_epi32, _mm256_min_epi32,
            _mm256_setzero_si256(), bits(_mm256_set1_ps($t_max))
        );
        let wide = _mm256_add_epi32(t1, _mm256_set1_epi32(FAR_ULPS + 1));
        let hit = _mm256_cmpgt_epi32(wide, t0);
        (
            _mm256_movemask_ps(_mm256_castsi256_ps(hit)) as u32,
            ($key)(_mm256_castsi256_ps(t0), _mm256_castsi256_ps(t1)),
        )
    }};
    // The entry `max(near…, $zero)` and exit `min(far…, $t_max)` with the given operations,
    // the accumulator second.
    (@fold $br:expr, $node:expr, $near:expr, $far:expr, $max:path, $min:path, $zero:expr, $t_max:expr) => {{
        let node: &Node8 = $node;
        let Rows {
            near: near_rows,
            far: far_rows,
        } = $br.rows;
        let (near, far) = (&$near, &$far);
        let t0 = $max(
            near(Rows::row(node, near_rows[2]), 2),
            $max(
                near(Rows::row(node, near_rows[1]), 1),
                $max(near(Rows::row(node, near_rows[0]), 0), $zero),
            ),
        );
        let t1 = $min(
            far(Rows::row(node, far_rows[2]), 2),
            $min(
                far(Rows::row(node, far_rows[1]), 1),
                $min(far(Rows::row(node, far_rows[0]), 0), $t_max),
            ),
        );
        (t0, t1)
    }};
}

/// The key of a node test for closest hit: the entry distance `t0` (the order and the
/// pop-time cull).
macro_rules! entry_key {
    () => {
        |t0: __m256, _t1: __m256| t0
    };
}

/// The key of a node test for any hit: `t0 + t1` (`wide::any_key`, lane-wise), twice the distance to the middle of the
/// part of the ray inside the box (entry `t0`, exit `t1` clipped to `t_max`). The any-hit
/// query continues with the child of the largest key ([`farthest_lane`]): its rays start
/// on a surface, which the near children hold, and the middle of a child's segment, unlike
/// its entry alone, also counts how much of the ray lies inside it (measured against the
/// entry distance, the exit alone and the segment's length: crate README, "Issue 3, seventh
/// round"). Any-hit entries are pushed at distance 0, so the key is used for nothing else.
macro_rules! any_key {
    () => {
        |t0: __m256, t1: __m256| _mm256_add_ps(t0, t1)
    };
}

/// The mask of lanes of `$node` that the [`BoxRay`] `$br` enters before `$t_max`, and the
/// lanes' keys (`$key`: [`entry_key`] when not given): the subtract form
/// `(bound − origin)·inv` (a macro, so that it is expanded inside each AVX2 function: a
/// `#[target_feature]` function cannot be forced inline).
macro_rules! node_test {
    ($br:expr, $node:expr, $t_max:expr) => {
        node_test!($br, $node, $t_max, entry_key!())
    };
    ($br:expr, $node:expr, $t_max:expr, $key:expr) => {{
        let br: &BoxRay = $br;
        let slab = |v: __m256, k: usize| _mm256_mul_ps(_mm256_sub_ps(v, br.o[k]), br.inv[k]);
        fold_slabs!(br, $node, $t_max, slab, slab, $key)
    }};
}

/// [`node_test`] for an [`FmaRay`]: the FMA form `bound·inv − q`, one fused operation per
/// slab (`q_near` for the near planes, `q_far` for the far ones; see [`crate::raybox`]).
macro_rules! node_test_fma {
    ($br:expr, $node:expr, $t_max:expr) => {
        node_test_fma!($br, $node, $t_max, entry_key!())
    };
    ($br:expr, $node:expr, $t_max:expr, $key:expr) => {{
        let br: &FmaRay = $br;
        let near = |v: __m256, k: usize| _mm256_fmsub_ps(v, br.inv[k], br.q_near[k]);
        let far = |v: __m256, k: usize| _mm256_fmsub_ps(v, br.inv[k], br.q_far[k]);
        fold_slabs!(@bits br, $node, $t_max, near, far, $key)
    }};
}

/// [`node_test`] with the any-hit keys ([`any_key`]).
macro_rules! node_test_any {
    ($br:expr, $node:expr, $t_max:expr) => {
        node_test!($br, $node, $t_max, any_key!())
    };
}

/// [`node_test_fma`] with the any-hit keys ([`any_key`]).
macro_rules! node_test_fma_any {
    ($br:expr, $node:expr, $t_max:expr) => {
        node_test_fma!($br, $node, $t_max, any_key!())
    };
}

/// Continues with the nearest hit child of `node` and pushes the others, far first (closest
/// hit; `tn` holds the entry distances), or continues with the child of the largest key
/// ([`farthest_lane`]; `tn` holds the [`any_key`]s) and pushes the others in lane order
/// (any hit). Returns the child to visit; the same order as `wide::order_children`, so both
/// traversals visit the same nodes. Any-hit entries are pushed at distance 0, which the pop-time cull never
/// drops: an any-hit query keeps its `t_max`, and a child is pushed only if entered before
/// it, so the cull would not drop its distance either (and loading it costs an instruction
/// per push).
/// Plain scalar code (no `#[target_feature]`), so that it can be forced inline. Four or more
/// children of a closest-hit node go through the sorting network only in [`order_net`].
#[inline(always)]
fn order<const ANY: bool>(node: &Node8, mask: u32, tn: __m256, stack: &mut Stack) -> u32 {
    order_lanes::<ANY, false>(node, mask, tn, stack)
}

/// [`order`] for closest hit below the root: four or more hit children are pushed through
/// the sorting network ([`Stack::push_sorted`]: branch-free, where the insertion sort
/// mispredicts on incoherent rays); the same order. The root's children keep the insertion
/// sort, whose predicted branches let a coherent ray start on its first child sooner
/// (measured: the network at the root cost Sponza primary rays 1.5–3 %).
#[inline(always)]
fn order_net(node: &Node8, mask: u32, tn: __m256, stack: &mut Stack) -> u32 {
    order_lanes::<false, true>(node, mask, tn, stack)
}

/// [`order`] and [`order_net`] (`NETWORK`: whether closest hit sorts four or more children
/// with the network).
#[inline(always)]
fn order_lanes<const ANY: bool, const NETWORK: bool>(
    node: &Node8,
    mut mask: u32,
    keys: __m256,
    stack: &mut Stack,
) -> u32 {
    let full_mask = mask;
    let first = mask.trailing_zeros() as usize;
    if mask & (mask - 1) == 0 {
        return node.children[first];
    }
    // Only here, with two or more children hit, are the keys stored to be indexed.
    let tn = &lanes(keys);
    if ANY {
        let far = farthest_lane(mask, tn);
        mask &= !(1 << far);
        while mask != 0 {
            let lane = mask.trailing_zeros() as usize;
            stack.push(node.children[lane], 0.0);
            mask &= mask - 1;
        }
        return node.children[far];
    }
    mask &= mask - 1;
    let second = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    if mask == 0 {
        if tn[second] < tn[first] {
            stack.push(node.children[first], tn[first]);
            return node.children[second];
        }
        stack.push(node.children[second], tn[second]);
        return node.children[first];
    }
    if !ANY && NETWORK && mask & (mask - 1) != 0 {
        // SAFETY: a `Stack` exists only on a CPU with AVX2 (`Stack::new`).
        return unsafe { stack.push_sorted(node, full_mask, keys) };
    }
    // Three or more: non-negative floats order like their bits; the low three bits carry the
    // lane (rounding the distance down keeps the pop-time cull conservative).
    let key = |lane: usize| (tn[lane].to_bits() & !7) | lane as u32;
    let mut keys = [key(first), key(second), 0, 0, 0, 0, 0, 0];
    let mut n = 2;
    while mask != 0 {
        keys[n] = key(mask.trailing_zeros() as usize);
        n += 1;
        mask &= mask - 1;
    }
    sort_keys(&mut keys[..n]);
    for &k in keys[1..n].iter().rev() {
        stack.push(node.children[(k & 7) as usize], f32::from_bits(k & !7));
    }
    node.children[(keys[0] & 7) as usize]
}

/// The closest hit among `groups`, as `(group, lane, t, b1, b2)` (the winner's barycentrics
/// computed once, at the end: [`with_barycentrics`]). `stack_need` of the tree must be below
/// [`STACK`]. The work goes to `tally` (`()` for the plain query: no cost). The subtract form
/// of the box test (the scalar kernel's arithmetic, so the scalar kernel's visits and
/// counts).
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn closest<T: GroupTally>(
    nodes: &[Node8],
    groups: &[Tri4],
    ray: &Ray,
    tally: &mut T,
) -> Option<GroupHit> {
    // The root test alone, so that a ray that misses it (most primary rays of a typical
    // frame) costs one division and one node test.
    let br = BoxRay::new(ray);
    tally.node();
    let (mask, tn) = node_test!(&br, &nodes[0], ray.t_max);
    if mask == 0 {
        return None;
    }
    closest_from_root(nodes, groups, ray, &br, mask, tn, tally)
}

/// The closest-hit traversal loop below the root, whose hit lanes are `$mask` (entry
/// distances `$tn`), with the box test `$test` on the prepared ray `$br` and the group test
/// `$lane` (a macro, for the reason given at [`node_test`]); evaluates to the answer.
macro_rules! closest_loop {
    ($test:ident, $lane:ident, $nodes:expr, $groups:expr, $ray:expr, $br:expr, $mask:expr, $tn:expr, $tally:expr) => {{
        let (nodes, groups, ray): (&[Node8], &[Tri4], &Ray) = ($nodes, $groups, $ray);
        let (br, tally) = ($br, $tally);
        let mut t_max = ray.t_max;
        let mut best: Option<(u32, u32, f32)> = None;
        let r4 = &Ray4::from_ray(ray);
        let mut stack = Stack::new();
        let mut cur = order::<false>(&nodes[0], $mask, $tn, &mut stack);
        let prefetch = nodes.len() > crate::packet8::PREFETCH_ABOVE;
        let found = 'query: loop {
            while cur & LEAF_BIT == 0 {
                let node = &nodes[cur as usize];
                tally.node();
                let (mask, tn) = $test!(br, node, t_max);
                if mask == 0 {
                    match stack.pop_within(t_max) {
                        Some(c) => {
                            cur = c;
                            continue;
                        }
                        None => break 'query best,
                    }
                }
                // Large trees: the children entered, which the ray may visit after the
                // nearest one, prefetched (`packet8::PREFETCH_ABOVE`).
                if prefetch {
                    crate::packet8::prefetch_children(nodes, node, mask);
                }
                cur = order_net(node, mask, tn, &mut stack);
            }
            // `black_box`: the triangle test reads the prepared ray from memory at each leaf
            // instead of keeping it in registers the box test needs across the whole loop
            // (fewer instructions for closest hit; more for any hit, which keeps it in
            // registers).
            let r4 = std::hint::black_box(r4);
            let (first, count) = decode_leaf(cur);
            for gi in first..first + count {
                tally.group(gi);
                if let Some((lane, t)) = $lane(&groups[gi as usize], r4, t_max) {
                    t_max = t;
                    best = Some((gi, lane, t));
                }
            }
            match stack.pop_within(t_max) {
                Some(c) => cur = c,
                None => break 'query best,
            }
        };
        found.map(|(g, lane, t)| with_barycentrics(groups, &r4.ray, g, lane, t))
    }};
}

/// The closest hit `(g, lane)` at `t` with its barycentrics: [`barycentrics`] on the ray as
/// the traversal prepared it (bit for bit what the triangle kernel would return, without its
/// tests, and without preparing the ray again).
#[inline(always)]
fn with_barycentrics(groups: &[Tri4], ray: &WatertightRay, g: u32, lane: u32, t: f32) -> GroupHit {
    let [v0, v1, v2] = groups[g as usize].triangle(lane as usize);
    let (b1, b2) = barycentrics(ray, v0, v1, v2);
    debug_assert_eq!(
        crate::triangle::intersect_triangle(ray, f32::INFINITY, v0, v1, v2).map(|h| (
            h.t.to_bits(),
            h.b1.to_bits(),
            h.b2.to_bits()
        )),
        Some((t.to_bits(), b1.to_bits(), b2.to_bits()))
    );
    (g, lane, t, b1, b2)
}

#[inline(never)]
#[target_feature(enable = "avx2")]
fn closest_from_root<T: GroupTally>(
    nodes: &[Node8],
    groups: &[Tri4],
    ray: &Ray,
    br: &BoxRay,
    mask: u32,
    tn: __m256,
    tally: &mut T,
) -> Option<GroupHit> {
    let br = &BoxRay { ..*br };
    closest_loop!(
        node_test,
        closest_lane,
        nodes,
        groups,
        ray,
        br,
        mask,
        tn,
        tally
    )
}

/// [`closest`] with the FMA form of the box test below the root for every ray it applies to
/// ([`FmaRay::new`]; the others take [`closest`]'s loop). The root is tested in the subtract
/// form, so that a ray that misses it costs what it costs in [`closest`]. Both forms are
/// conservative, so the hit is the same; the FMA form may visit a few more boxes (those the
/// ray misses by less than its error bound) and order children entered at nearly the same
/// distance differently.
///
/// One function with its loop (not a call of the loop below the root, as before): the root
/// test's `1/d` is the FMA form's too, and a ray that enters the root pays no call, no
/// second frame and no result through memory (crate README, "Issue 3, ninth round (one-ray
/// closest): the ray's setup").
#[inline]
#[target_feature(enable = "avx2,fma")]
pub(crate) fn closest_fma(nodes: &[Node8], groups: &[Tri4], ray: &Ray) -> Option<GroupHit> {
    let inv = inv_dir(ray);
    let br = BoxRay::from_inv(ray, inv);
    let (mask, tn) = node_test!(&br, &nodes[0], ray.t_max);
    if mask == 0 {
        return None;
    }
    let Some(br) = FmaRay::from_inv(ray, inv) else {
        // A box ray made here, not `&br`: a reference to `br` would have it stored to memory
        // before the root test, also for the rays that miss the root.
        let br = BoxRay::from_inv(ray, inv);
        return closest_from_root(nodes, groups, ray, &br, mask, tn, &mut ());
    };
    closest_loop!(
        node_test_fma,
        closest_lane_fma,
        nodes,
        groups,
        ray,
        &br,
        mask,
        tn,
        &mut ()
    )
}

/// The any-hit traversal loop from the child reference `$cur`, the rest of the work on
/// `$stack`, with the box test `$test` and the group test `$any` (a macro, for the reason
/// given at [`node_test`]); it returns from the enclosing function with the answer.
macro_rules! any_loop {
    ($test:ident, $any:path, $nodes:expr, $groups:expr, $br:expr, $r4:expr, $t_max:expr, $stack:expr, $cur:expr) => {{
        let (nodes, groups, r4, t_max): (&[Node8], &[Tri4], &Ray4, f32) =
            ($nodes, $groups, $r4, $t_max);
        let br = $br;
        let stack: &mut Stack = $stack;
        let mut cur: u32 = $cur;
        loop {
            while cur & LEAF_BIT == 0 {
                let node = &nodes[cur as usize];
                let (mask, tn) = $test!(br, node, t_max);
                if mask == 0 {
                    match stack.pop_within(t_max) {
                        Some(c) => {
                            cur = c;
                            continue;
                        }
                        None => return false,
                    }
                }
                cur = order::<true>(node, mask, tn, stack);
            }
            let (first, count) = decode_leaf(cur);
            for gi in first..first + count {
                if $any(&groups[gi as usize], r4, t_max) {
                    return true;
                }
            }
            match stack.pop_within(t_max) {
                Some(c) => cur = c,
                None => return false,
            }
        }
    }};
}

/// Whether any triangle of `groups` is hit; `stack_need` of the tree must be below [`STACK`].
/// The subtract form of the box test.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn any(nodes: &[Node8], groups: &[Tri4], ray: &Ray) -> bool {
    let br = BoxRay::new(ray);
    let (mask, tn) = node_test_any!(&br, &nodes[0], ray.t_max);
    mask != 0 && any_from_root(nodes, groups, ray, &br, mask, tn)
}

/// [`any`] with the FMA form of the box test where it applies to `ray` (see [`closest_fma`];
/// [`any`] otherwise), the root included: unlike a camera ray, a shadow ray starts on the
/// mesh and nearly always enters the root, so a root test in the subtract form first would
/// cost it a second division and ray preparation.
#[inline]
#[target_feature(enable = "avx2,fma")]
pub(crate) fn any_fma(nodes: &[Node8], groups: &[Tri4], ray: &Ray) -> bool {
    any_from_root_fma(nodes, groups, ray)
}

#[inline(never)]
#[target_feature(enable = "avx2")]
fn any_from_root(
    nodes: &[Node8],
    groups: &[Tri4],
    ray: &Ray,
    br: &BoxRay,
    mask: u32,
    tn: __m256,
) -> bool {
    let br = &BoxRay { ..*br };
    let t_max = ray.t_max;
    let r4 = &Ray4::from_ray(ray);
    let mut stack = Stack::new();
    let cur = order::<true>(&nodes[0], mask, tn, &mut stack);
    any_loop!(
        node_test_any,
        sse::any,
        nodes,
        groups,
        br,
        r4,
        t_max,
        &mut stack,
        cur
    )
}

/// The whole traversal of [`any_fma`] (the subtract form's, [`any`], for a ray the FMA form
/// does not apply to).
#[inline(never)]
#[target_feature(enable = "avx2,fma")]
fn any_from_root_fma(nodes: &[Node8], groups: &[Tri4], ray: &Ray) -> bool {
    let Some(br) = FmaRay::new(ray) else {
        return any(nodes, groups, ray);
    };
    let br = &br;
    let t_max = ray.t_max;
    let (mask, tn) = node_test_fma_any!(br, &nodes[0], t_max);
    if mask == 0 {
        return false;
    }
    let r4 = &Ray4::from_ray(ray);
    let mut stack = Stack::new();
    let cur = order::<true>(&nodes[0], mask, tn, &mut stack);
    any_loop!(
        node_test_fma_any,
        sse::any,
        nodes,
        groups,
        br,
        r4,
        t_max,
        &mut stack,
        cur
    )
}

/// Whether `ray` hits any triangle under the child references `entries` (subtrees or
/// leaves of `nodes`, searched last to first): the one-ray any-hit traversal resumed where a
/// packet left off ([`crate::packet8::any`]). Every entry is searched in full (no box test
/// of its own), so the answer is the one-ray query's over those subtrees. `entries` must hold
/// at most one more reference than `stack_need`, which must be below [`STACK`]. The
/// subtract form of the box test ([`any_from_entries_fma`] the FMA form).
#[inline(never)]
#[target_feature(enable = "avx2")]
pub(crate) fn any_from_entries(
    nodes: &[Node8],
    groups: &[Tri4],
    ray: &Ray,
    r4: &Ray4,
    entries: &[u32],
) -> bool {
    let Some((&cur, rest)) = entries.split_last() else {
        return false;
    };
    let br = &BoxRay::new(ray);
    let mut stack = Stack::new();
    for &e in rest {
        // Distance 0: never culled by `pop_within` (a ray's `t_max` is positive).
        stack.push(e, 0.0);
    }
    any_loop!(
        node_test_any,
        sse::any_entries,
        nodes,
        groups,
        br,
        r4,
        ray.t_max,
        &mut stack,
        cur
    )
}

/// [`any_from_entries`] with the FMA form of the box test where it applies to `ray` (see
/// [`closest_fma`]; the subtract form's loop otherwise). Both forms are conservative, so the
/// answer is the same.
#[inline(never)]
#[target_feature(enable = "avx2,fma")]
pub(crate) fn any_from_entries_fma(
    nodes: &[Node8],
    groups: &[Tri4],
    ray: &Ray,
    r4: &Ray4,
    entries: &[u32],
) -> bool {
    let Some(br) = FmaRay::new(ray) else {
        return any_from_entries(nodes, groups, ray, r4, entries);
    };
    let Some((&cur, rest)) = entries.split_last() else {
        return false;
    };
    let br = &br;
    let mut stack = Stack::new();
    for &e in rest {
        // Distance 0: never culled by `pop_within` (a ray's `t_max` is positive).
        stack.push(e, 0.0);
    }
    any_loop!(
        node_test_fma_any,
        sse::any_entries_fma,
        nodes,
        groups,
        br,
        r4,
        ray.t_max,
        &mut stack,
        cur
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raybox::fma_terms;
    use prism_math::{Aabb, Vec3};

    /// A node test's answer: the hit mask and the eight entry distances.
    type Lanes8 = (u32, [f32; 8]);

    /// The eight lanes as the node test's keys vector (the inverse of [`lanes`]).
    fn lanes_in(tn: [f32; 8]) -> __m256 {
        // SAFETY: both are 32 bytes of plain data, every bit pattern valid.
        unsafe { std::mem::transmute::<[f32; 8], __m256>(tn) }
    }

    /// The node test of `ray` in both forms (`None` for the FMA form where it does not apply).
    #[target_feature(enable = "avx2,fma")]
    fn both_forms(node: &Node8, ray: &Ray) -> (Lanes8, Option<Lanes8>) {
        let (m, k) = node_test!(&BoxRay::new(ray), node, ray.t_max);
        let fma = FmaRay::new(ray).map(|br| {
            let (m, k) = node_test_fma!(&br, node, ray.t_max);
            (m, lanes(k))
        });
        ((m, lanes(k)), fma)
    }

    /// The slab test in `f64`: entry and exit distance of the box `[lo, hi]` (clipped to
    /// `[0, t_max]`) for the exact ray (the `f32` origin and direction; coordinate differences
    /// are exact in `f64` for the magnitudes used below, and each distance is rounded once,
    /// monotonically, so an exact hit is an `f64` hit).
    fn slabs_f64(ray: &Ray, lo: [f32; 3], hi: [f32; 3]) -> (f64, f64) {
        let (mut t0, mut t1) = (0.0f64, f64::from(ray.t_max));
        for k in 0..3 {
            let (o, d) = (f64::from(ray.origin[k]), f64::from(ray.dir[k]));
            if d == 0.0 {
                // Parallel to the slab: inside it (boundaries included) or a miss.
                if o < f64::from(lo[k]) || o > f64::from(hi[k]) {
                    return (f64::INFINITY, 0.0);
                }
                continue;
            }
            let (a, b) = ((f64::from(lo[k]) - o) / d, (f64::from(hi[k]) - o) / d);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        (t0, t1)
    }

    /// The FMA form's origin terms bracket the exact product `o·(1/d)`, checked in `f64`
    /// (where the product of two `f32` is exact), down to subnormal products.
    #[test]
    fn fma_terms_bracket_the_exact_origin_product() {
        let mut bits = crate::test_rng::bits32(0x2545_F491_4F6C_DD1Du64);
        let mut checked = 0;
        while checked < 200_000 {
            // Any finite bit patterns: all exponents, subnormals included.
            let (o, d) = (f32::from_bits(bits()), f32::from_bits(bits()));
            let inv = 1.0 / d;
            let (qn, qf) = fma_terms(o, inv);
            if !(o.is_finite() && inv.is_normal() && qn.is_finite() && qf.is_finite()) {
                continue;
            }
            let exact = f64::from(o) * f64::from(inv);
            assert!(
                f64::from(qn) >= exact && f64::from(qf) <= exact,
                "{o:e} {d:e}"
            );
            checked += 1;
        }
    }

    /// `FmaRay::new` computes `fma_terms` bit for bit, and declines rays with a zero, tiny
    /// or huge direction component.
    #[test]
    fn fma_ray_is_the_scalar_terms_and_declines_what_it_must() {
        if !(std::arch::is_x86_feature_detected!("avx2") && fma_detected()) {
            return;
        }
        let lane0 = |v: __m256| {
            let mut a = [0.0f32; 8];
            // SAFETY: `a` is a writable `[f32; 8]`, exactly the 32 bytes `storeu` writes.
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
            a[0]
        };
        let o = Vec3::new(1.0e4, -3.5, 7.0e-3);
        let d = Vec3::new(0.3, -1.0e-5, 2.0);
        // SAFETY: AVX2 and FMA were detected above.
        let br = unsafe { FmaRay::new(&Ray::new(o, d)) }.unwrap();
        for k in 0..3 {
            let inv = 1.0 / d[k];
            let (qn, qf) = fma_terms(o[k], inv);
            assert_eq!(lane0(br.inv[k]).to_bits(), inv.to_bits());
            assert_eq!(lane0(br.q_near[k]).to_bits(), qn.to_bits());
            assert_eq!(lane0(br.q_far[k]).to_bits(), qf.to_bits());
        }
        assert_eq!((br.rows.near, br.rows.far), ([0, 96, 128], [32, 64, 160]));
        for d in [
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(1.0, -0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0e-39),
            Vec3::new(1.0, 3.0e38, 1.0),
        ] {
            // SAFETY: as above.
            assert!(unsafe { FmaRay::new(&Ray::new(o, d)) }.is_none(), "{d:?}");
        }
        // `q = o·inv ± e` overflows.
        let ray = Ray::new(Vec3::new(3.0e38, 0.0, 0.0), Vec3::new(0.1, 1.0, 1.0));
        // SAFETY: as above.
        assert!(unsafe { FmaRay::new(&ray) }.is_none());
    }

    /// `FmaRay::new` declines exactly the rays whose scalar terms (`raybox::fma_terms`) are
    /// not all usable: a `1/d` that is not normal, or a `q` that is not finite. Random bit
    /// patterns for the origin and direction (all exponents, NaN and ∞ included).
    #[test]
    fn fma_ray_declines_exactly_the_unusable_terms() {
        if !(std::arch::is_x86_feature_detected!("avx2") && fma_detected()) {
            return;
        }
        let mut bits = crate::test_rng::bits32(0x9E37_79B9_7F4A_7C15u64);
        let (mut taken, mut declined) = (0, 0);
        for case in 0..100_000 {
            let mut v = || {
                // Mostly ordinary magnitudes, so that both answers come up.
                let b = bits();
                if case % 4 == 0 {
                    f32::from_bits(b)
                } else {
                    f32::from_bits((b & 0x807F_FFFF) | ((b >> 8 & 0x1F) + 110) << 23)
                }
            };
            let (o, d) = (Vec3::new(v(), v(), v()), Vec3::new(v(), v(), v()));
            let usable = (0..3).all(|k| {
                let inv = 1.0 / d[k];
                let (qn, qf) = fma_terms(o[k], inv);
                inv.is_normal() && qn.is_finite() && qf.is_finite()
            });
            // SAFETY: AVX2 and FMA were detected above.
            let got = unsafe { FmaRay::new(&Ray::new(o, d)) }.is_some();
            assert_eq!(got, usable, "{o:?} {d:?}");
            if got {
                taken += 1;
            } else {
                declined += 1;
            }
        }
        assert!(taken > 50_000 && declined > 5_000, "{taken} {declined}");
    }

    /// Both forms of the node test never cull a box the exact ray passes through (the `f64`
    /// slab test), and their entry distances are at most the exact one widened by a few ulps
    /// (the pop-time cull relies on it). The boxes are aimed at the FMA form's error: origins
    /// far from 0 (so `|o·inv|` is large), box planes through the origin or within a few
    /// ulps of it (rays leaving a surface), boxes touching the ray at one point, flat boxes,
    /// steep directions (large `1/d`) and `t_max` at a box's entry.
    #[test]
    fn both_node_tests_are_conservative_near_the_origin() {
        if !(std::arch::is_x86_feature_detected!("avx2") && fma_detected()) {
            return;
        }
        let mut f = crate::test_rng::unit_floats(0x9E37_79B9_7F4A_7C15u64);
        let ulps = |x: f32, n: i32| {
            let mut x = x;
            for _ in 0..n.abs() {
                x = if n > 0 { x.next_up() } else { x.next_down() };
            }
            x
        };
        let (mut hits, mut misses, mut fma_rays) = (0u32, 0u32, 0u32);
        for case in 0..20_000 {
            let base = [0.0f32, 1.0, 1.0e3, -1.0e4, 3.0e4][case % 5];
            let o = Vec3::new(
                base + f() * 4.0 - 2.0,
                -base + f() * 4.0 - 2.0,
                0.5 * base + f() - 0.5,
            );
            let mut d = Vec3::new(f() - 0.5, f() - 0.5, f() - 0.5);
            if case % 7 == 0 {
                d.y *= 1.0e-4;
            }
            if case % 11 == 0 {
                d.x = 0.0;
            }
            if d.x == 0.0 && d.y == 0.0 && d.z == 0.0 {
                d = Vec3::Z;
            }
            let point = |t: f32| o + d * t;
            let mut node = Node8::EMPTY;
            let mut boxes = [([0.0f32; 3], [0.0f32; 3]); 8];
            for (lane, b) in boxes.iter_mut().enumerate() {
                let size = [1.0e-3, 0.1, 2.0, 0.0][(case + lane) % 4];
                let c = match lane % 4 {
                    // Around the origin.
                    0 => o,
                    // Around a point on the ray, near or far.
                    1 => point([1.0e-6, 1.0e-3, 1.0, 30.0][case % 4] * f()),
                    // Anywhere near the ray.
                    2 => point(f() * 3.0) + Vec3::new(f() - 0.5, f() - 0.5, f() - 0.5),
                    // A box the ray touches at one point.
                    _ => point(f() * 2.0),
                };
                let mut lo = (c - Vec3::splat(size * f())).to_array();
                let mut hi = (c + Vec3::splat(size * f())).to_array();
                // A plane through the origin, or a few ulps off it.
                let k = (case + lane) % 3;
                let off = (case % 7) as i32 - 3;
                match (case / 3 + lane) % 4 {
                    0 => lo[k] = ulps(o[k], off),
                    1 => hi[k] = ulps(o[k], off),
                    _ => {}
                }
                if lo[k] > hi[k] {
                    std::mem::swap(&mut lo[k], &mut hi[k]);
                }
                *b = (lo, hi);
                node.set_lane_bounds(lane, Aabb::new(lo.into(), hi.into()));
            }
            let t_max = match case % 5 {
                0 => slabs_f64(&Ray::new(o, d), boxes[1].0, boxes[1].1).0 as f32,
                1 => f() * 4.0,
                _ => f32::INFINITY,
            };
            let ray = Ray::segment(o, d, t_max.max(f32::MIN_POSITIVE));
            // SAFETY: AVX2 and FMA were detected above.
            let ((sub_mask, sub_tn), fma) = unsafe { both_forms(&node, &ray) };
            fma_rays += u32::from(fma.is_some());
            for (lane, &(lo, hi)) in boxes.iter().enumerate() {
                let (t0, t1) = slabs_f64(&ray, lo, hi);
                for (form, mask, tn) in [("sub", sub_mask, sub_tn)]
                    .into_iter()
                    .chain(fma.map(|(m, tn)| ("fma", m, tn)))
                {
                    let hit = mask >> lane & 1 == 1;
                    if t0 <= t1 {
                        assert!(
                            hit,
                            "{form} culls: case {case} lane {lane} {ray:?} {lo:?} {hi:?}"
                        );
                        let bound = t0 * (1.0 + 4.0 * f64::from(f32::EPSILON));
                        assert!(
                            f64::from(tn[lane]) <= bound,
                            "{form} entry {} > {t0}: case {case} lane {lane}",
                            tn[lane]
                        );
                        hits += 1;
                    } else if !hit {
                        misses += 1;
                    }
                }
            }
        }
        // The cases are not all trivial: both outcomes come up, and most rays take the FMA
        // form.
        assert!(hits > 50_000 && misses > 50_000, "{hits} {misses}");
        assert!(fma_rays > 15_000, "{fma_rays}");
    }

    /// The FMA form's fold on the bits keeps every lane its floating-point fold (the same
    /// FMA distances, `t0 ≤ fl(t1·ROBUST_FAR)`) keeps, with the same keys bit for bit for
    /// both queries, except a lane whose exit is `−0`, which the exact ray must miss (the
    /// `f64` slab test; `crate::raybox`, "The fold on the bits"). Bounds at and a few ulps
    /// around the origin's coordinates and the ray's points, ±0, huge and empty (±∞) lanes,
    /// and `t_max` of 0, a box's entry or ∞.
    #[test]
    fn bits_fold_keeps_what_the_float_fold_keeps() {
        if !(std::arch::is_x86_feature_detected!("avx2") && fma_detected()) {
            return;
        }
        /// A fold's answer: the mask, the entry and the exit distances.
        type Fold = (u32, [f32; 8], [f32; 8]);
        /// Both folds of the FMA form: floating point, then on the bits.
        #[target_feature(enable = "avx2,fma")]
        fn folds(node: &Node8, ray: &Ray) -> Option<[Fold; 2]> {
            let br = &FmaRay::new(ray)?;
            let near = |v: __m256, k: usize| _mm256_fmsub_ps(v, br.inv[k], br.q_near[k]);
            let far = |v: __m256, k: usize| _mm256_fmsub_ps(v, br.inv[k], br.q_far[k]);
            let both = |t0: __m256, t1: __m256| (lanes(t0), lanes(t1));
            let (m, (k0, k1)) = fold_slabs!(br, node, ray.t_max, near, far, both);
            let (bm, (b0, b1)) = fold_slabs!(@bits br, node, ray.t_max, near, far, both);
            let (cm, ck) = node_test_fma!(br, node, ray.t_max);
            let (am, ak) = node_test_fma_any!(br, node, ray.t_max);
            assert_eq!((cm, am), (bm, bm));
            // The kernels' node tests are this fold, keys included.
            let bits = |a: [f32; 8]| a.map(f32::to_bits);
            let any_keys: [f32; 8] = std::array::from_fn(|l| b0[l] + b1[l]);
            assert_eq!(
                [bits(lanes(ck)), bits(lanes(ak))],
                [bits(b0), bits(any_keys)]
            );
            Some([(m, k0, k1), (bm, b0, b1)])
        }
        let mut f = crate::test_rng::unit_floats(0x2545_F491_4F6C_DD1Du64);
        let step = |x: f32, n: i32| {
            (0..n.abs()).fold(x, |x, _| if n > 0 { x.next_up() } else { x.next_down() })
        };
        let (mut kept, mut extra, mut dropped, mut rays) = (0u32, 0u32, 0u32, 0u32);
        for case in 0..20_001 {
            let base = [0.0f32, 1.0, -7.5e2, 3.0e4][case % 4];
            let mut o = Vec3::new(base + f() - 0.5, f() * 2.0 - 1.0, -base + f() - 0.5);
            let mut d = Vec3::new(f() - 0.5, f() - 0.5, f() - 0.5);
            if case == 20_000 {
                // The `−0` exit (module docs of `raybox`, item 3): `p = o·inv = e`, so
                // `q_far = +0`, and the far plane `max = −0` gives `fma(−0, 1, −0) = −0`;
                // the origin lies beyond that plane, so the exact ray misses the box.
                o = Vec3::new(f32::from_bits(0x0080_0002), 0.0, 0.0);
                d = Vec3::new(1.0, 0.5, 0.25);
            }
            let mut node = Node8::EMPTY;
            let mut boxes = [([0.0f32; 3], [0.0f32; 3]); 8];
            for (lane, b) in boxes.iter_mut().enumerate() {
                if (case + lane) % 9 == 0 {
                    continue; // Empty: min +∞, max −∞.
                }
                let c = o + d * [0.0, 1.0e-6, 0.01, 1.0, 40.0][(case + lane) % 5] * f();
                let size = [0.0f32, 1.0e-4, 0.3, 5.0][(case / 5 + lane) % 4] * f();
                let (mut lo, mut hi) = (
                    (c - Vec3::splat(size)).to_array(),
                    (c + Vec3::splat(size)).to_array(),
                );
                let k = (case + 2 * lane) % 3;
                match (case / 3 + lane) % 7 {
                    0 => lo[k] = step(o[k], (case % 5) as i32 - 2),
                    1 => hi[k] = step(o[k], (case % 5) as i32 - 2),
                    2 => lo[k] = [0.0, -0.0][case % 2],
                    3 => hi[k] = [0.0, -0.0][case % 2],
                    4 => hi[k] = 1.0e30,
                    _ => {}
                }
                if lo[k] > hi[k] {
                    std::mem::swap(&mut lo[k], &mut hi[k]);
                }
                *b = (lo, hi);
                node.set_lane_bounds(lane, Aabb::new(lo.into(), hi.into()));
            }
            if case == 20_000 {
                boxes[0] = ([-1.0, -1.0, -1.0], [-0.0, 1.0, 1.0]);
                let (lo, hi) = boxes[0];
                node.set_lane_bounds(0, Aabb::new(lo.into(), hi.into()));
            }
            let t_max = match case % 4 {
                0 => 0.0,
                1 => slabs_f64(&Ray::new(o, d), boxes[1].0, boxes[1].1).0 as f32,
                2 => f() * 3.0,
                _ => f32::INFINITY,
            };
            let ray = Ray::segment(o, d, t_max);
            // SAFETY: AVX2 and FMA were detected above.
            let Some([(m, k0, k1), (bm, b0, b1)]) = (unsafe { folds(&node, &ray) }) else {
                continue;
            };
            rays += 1;
            for lane in 0..8 {
                let (float_keeps, bits_keeps) = (m >> lane & 1 == 1, bm >> lane & 1 == 1);
                if float_keeps && !bits_keeps {
                    let (lo, hi) = boxes[lane];
                    let (t0, t1) = slabs_f64(&ray, lo, hi);
                    assert!(
                        b1[lane].to_bits() == (-0.0f32).to_bits() && t0 > t1,
                        "bits fold culls a kept box: case {case} lane {lane} {ray:?}"
                    );
                    dropped += 1;
                    continue;
                }
                if float_keeps {
                    assert_eq!(
                        k0[lane].to_bits(),
                        b0[lane].to_bits(),
                        "case {case} lane {lane}"
                    );
                    assert_eq!(
                        k1[lane].to_bits(),
                        b1[lane].to_bits(),
                        "case {case} lane {lane}"
                    );
                    kept += 1;
                } else if bits_keeps {
                    extra += 1;
                }
            }
        }
        assert!(
            rays > 15_000 && kept > 30_000 && dropped == 1,
            "{rays} {kept} {extra} {dropped}"
        );
    }

    /// `Rows::new` gives, for every octant (a `−0` component counting as negative), the
    /// offsets `8·row` of the near and far rows, and `Rows::row` loads exactly that row.
    #[test]
    fn rows_are_the_octant_rows_of_the_node() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut node = Node8::EMPTY;
        for (r, row) in node.bounds.iter_mut().enumerate() {
            *row = std::array::from_fn(|l| (10 * r + l) as f32);
        }
        /// The loaded row, back as an array.
        #[target_feature(enable = "avx2")]
        fn load(node: &Node8, off: usize) -> [f32; 8] {
            lanes(Rows::row(node, off))
        }
        for octant in 0..16u32 {
            let c = |k: u32| match (octant >> k & 1, octant >> 3) {
                (1, 0) => -1.0,
                (1, _) => -0.0,
                _ => 0.5,
            };
            let ray = Ray::new(Vec3::ZERO, Vec3::new(c(0), c(1), c(2)));
            let rows = Rows::new(&ray);
            let signs: u32 = (0..3)
                .map(|k| u32::from(ray.dir[k].is_sign_negative()) << k)
                .sum();
            let from_signs = Rows::from_signs(signs | 0b1000);
            assert_eq!((rows.near, rows.far), (from_signs.near, from_signs.far));
            for k in 0..3 {
                let neg = usize::from(ray.dir[k].is_sign_negative());
                assert_eq!(rows.near[k], 32 * (2 * k + neg), "{octant} {k}");
                assert_eq!(rows.far[k], 32 * (2 * k + 1 - neg), "{octant} {k}");
                for off in [rows.near[k], rows.far[k]] {
                    // SAFETY: AVX2 was detected above.
                    assert_eq!(unsafe { load(&node, off) }, node.bounds[off / 32]);
                }
            }
        }
    }

    /// `Stack::push_sorted` pushes what the scalar insertion sort of `order` pushes (the
    /// keys `(distance bits & !7) | lane` sorted, far first) and returns the nearest lane's
    /// child, for every mask of four or more lanes, with distances that tie exactly or differ
    /// only in the three low bits, on top of entries already on the stack.
    #[test]
    fn sorted_push_is_the_insertion_sort_order() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut f = crate::test_rng::unit_floats(0x5851_F42D_4C95_7F2Du64);
        let mut node = Node8::EMPTY;
        node.children = [40, 41, 42, 43, 44, 45, 46, 47];
        let mut checked = 0;
        for round in 0..40 {
            let base = [0.0f32, 1.0e-3, 2.5, 1.0e6][round % 4];
            let tn: [f32; 8] = std::array::from_fn(|_| match (f() * 4.0) as u32 {
                // Exact ties.
                0 => base,
                // Within the key's dropped low bits of `base`.
                1 => f32::from_bits(base.to_bits() | (f() * 8.0) as u32),
                _ => base + f() * 10.0,
            });
            for mask in (0u32..256).filter(|m| m.count_ones() >= 4) {
                let key = |lane: u32| (tn[lane as usize].to_bits() & !7) | lane;
                let mut keys: Vec<u32> = (0..8).filter(|l| mask >> l & 1 == 1).map(key).collect();
                sort_keys(&mut keys);
                // SAFETY: AVX2 was detected above.
                let mut s = unsafe { Stack::new() };
                let below = round % 3;
                for i in 0..below {
                    s.push(7 + i as u32, 0.0);
                }
                // SAFETY: as above.
                let next = unsafe { s.push_sorted(&node, mask, lanes_in(tn)) };
                assert_eq!(
                    next,
                    node.children[(keys[0] & 7) as usize],
                    "{mask:#b} {tn:?}"
                );
                for &k in &keys[1..] {
                    let want = node.children[(k & 7) as usize];
                    assert_eq!(s.pop_within(f32::INFINITY), Some(want), "{mask:#b} {tn:?}");
                }
                for i in (0..below).rev() {
                    assert_eq!(s.pop_within(f32::INFINITY), Some(7 + i as u32));
                }
                assert_eq!(s.pop_within(f32::INFINITY), None);
                checked += 1;
            }
        }
        assert_eq!(checked, 40 * 163);
    }

    #[test]
    fn stack_is_lifo_and_culls_far_entries() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        // SAFETY: AVX2 was detected above.
        let mut s = unsafe { Stack::new() };
        s.push(1, 1.0);
        s.push(2, 5.0);
        s.push(3, 2.0);
        assert_eq!(s.pop_within(10.0), Some(3));
        // Entry 2 lies beyond t_max = 3 and is dropped; entry 1 is returned.
        assert_eq!(s.pop_within(3.0), Some(1));
        assert_eq!(s.pop_within(f32::INFINITY), None);
        // Full capacity round trip.
        for i in 0..STACK as u32 {
            s.push(i, i as f32);
        }
        for i in (0..STACK as u32).rev() {
            assert_eq!(s.pop_within(f32::INFINITY), Some(i));
        }
        assert_eq!(s.pop_within(f32::INFINITY), None);
    }
}
