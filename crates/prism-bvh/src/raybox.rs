//! Per-ray data for box tests, and the traversal stacks.
//!
//! The slab test (Kay & Kajiya 1986) is written in its octant form: for each axis the ray's
//! sign picks which of the box's two planes is entered first, so the test needs no `min`/`max`
//! per axis and an inverted ("empty") box, `min = +∞, max = −∞`, always misses. A zero
//! direction component gives `1/d = ±∞` (the sign bit of `d`, `−0` included, picks the octant);
//! a ray lying exactly in a slab's boundary plane then gets `0·∞ = NaN` for that plane, and
//! every `max`/`min` that folds the slab distances ignores a NaN operand, so such a ray counts
//! as inside the slab (boundaries are inclusive).
//!
//! The far distance (which includes the closest hit so far) is widened by [`ROBUST_FAR`]:
//! Ize ("Robust BVH Ray Traversal", JCGT 2013; pbrt-v3 §3.9.2) shows `1 + 2γ₃` suffices for
//! the slab arithmetic, so rounding never culls a box the exact ray passes through. We widen
//! to 16 ulps, so that a box is not culled either against a closest hit that a triangle inside
//! it beats only through the triangle kernel's own rounding of `t` (a few ulps, e.g. a
//! triangle lying in the box's entry face): every accelerator then finds exactly the
//! brute-force closest `t`. The cost is the visit of boxes entered at most 16 ulps beyond the
//! closest hit — none in practice.
//!
//! ## The FMA form (the AVX2 kernels of [`crate::kernel8`] on CPUs with FMA3)
//!
//! Embree's slab distance `bound·inv − origin·inv`, one FMA per slab with `origin·inv`
//! precomputed per ray, saves a subtraction and a register per slab, but is not conservative:
//! the rounding of `p = fl(o·inv)` is an absolute error of up to `u·|p|` (`u = 2⁻²⁴`), relative
//! to the origin's coordinate, not to the distance, so a box just ahead of an origin far from
//! 0 can be culled. We precompute instead, per ray and axis, `inv = fl(1/d)`, `p = fl(o·inv)`,
//! `e = fl(fl(|p|·4u) + 2⁻¹²⁶)` ([`FMA_REL`], [`FMA_ABS`]) and
//! `q_near = fl(p + e)`, `q_far = fl(p − e)`, and per node
//! `t_near = fma(bound_near, inv, −q_near)`, `t_far = fma(bound_far, inv, −q_far)` (one
//! rounding each). Write `P = o·inv` for the exact product, `T = (bound − o)·inv = bound·inv − P`
//! for the exact slab distance with the rounded reciprocal, and `E = (bound − o)/d` for the
//! exact one.
//!
//! 1. `q_near ≥ P ≥ q_far`. Rounding to nearest gives `|P − p| ≤ u|p| + 2⁻¹⁵⁰` (the second
//!    term for a subnormal `p`); `fl(|p|·4u) ≥ 4u|p| − 2⁻¹⁵⁰` (a multiplication by a power of
//!    two is exact unless it underflows); so `e ≥ (4u|p| + 2⁻¹²⁶ − 2⁻¹⁵⁰)(1 − u)` and
//!    (`e` is normal) and, the sum's rounding being at most `u|p + e| + 2⁻¹⁵⁰`,
//!    `q_near ≥ p + e(1 − u) − u|p| − 2⁻¹⁵⁰ ≥ p + (3 − 8u)u|p| + 2⁻¹²⁷ − 2⁻¹⁵⁰ ≥ P`;
//!    `q_far` likewise. (`fma_terms_bracket_the_exact_origin_product` checks it in `f64` over
//!    all exponents.)
//! 2. The FMA computes `bound·inv − q` exactly and rounds once, and rounding is monotone, so
//!    `t_near = fl(bound·inv − q_near) ≤ fl(T)` and `t_far ≥ fl(T)` for the far plane: the
//!    origin term moves the near distance only down and the far one only up.
//! 3. What is left is relative: `T = E(1 + δ₁)` (the rounding of `1/d`, `|δ₁| ≤ u` as `inv` is
//!    a normal number) and `fl(T) = T(1 + δ₂)`. So for a box the exact ray passes through
//!    within `[0, t_max]` (`t0* = max(0, E_near) ≤ t1* = min(t_max, E_far)`, hence every
//!    `E_far ≥ 0`): `t0 ≤ (1 + u)²·t0*` and `t1 ≥ (1 − u)²·t1*`, and `fl(t1·ROBUST_FAR) ≥
//!    (1 − u)³·ROBUST_FAR·t1* ≥ (1 + u)²·t1* ≥ t0` as `ROBUST_FAR ≥ (1 + u)²/(1 − u)³ ≈ 1 + 5u`.
//!    The subtract form's bound is `(1 + γ₃)/(1 − γ₃)`, about `1 + 6u` before the widening, so
//!    the FMA form leaves at least as much of [`ROBUST_FAR`] to the triangle kernel's rounding
//!    of `t` as the subtract form does, and its entry distances (`≤ (1 + u)²·t0*`) keep the
//!    pop-time cull conservative too.
//!
//! The FMA form applies only where every `inv` is a normal number and `q_near`, `q_far` are
//! finite: a zero direction component (`inv = ±∞`, where `bound·∞ − o·∞` is NaN instead of
//! the subtract form's `±∞`), a tiny one (`inv` overflows) or a huge one (`inv` subnormal, its
//! rounding no longer relative) sends the ray to the subtract form, chosen once per ray, so
//! the NaN rules above still hold for it. For an FMA-form ray no slab distance is NaN: `inv`
//! and `q` are finite and non-zero resp. finite, and the empty lanes' `±∞` bounds give `±∞`
//! with the subtract form's signs. Its looseness: a box missed by less than about `5u·|o·inv|`
//! (in distance units) may be visited; no box is culled that the subtract form keeps by more
//! than rounding. Distances in the subnormal range (below `2⁻¹²⁶`) are outside both
//! analyses, as before.
//!
//! ## The fold on the bits (the FMA form's node test)
//!
//! The FMA form folds its six slab distances on their bits, read as signed 32-bit integers
//! (`vpmaxsd`/`vpminsd`, as Embree does), and widens the exit on the bits too: a lane is kept
//! when `bits(t0) < bits(t1) + FAR_ULPS + 1`. So no floating-point operation follows the six
//! FMAs, which on Zen 1 share their two pipes with the floating-point `max`, `min`, multiply
//! and compare (measured in the crate README, "Issue 3, tenth round"). For an FMA-form ray no
//! slab distance is NaN (above); a NaN `t_max` finds nothing in either fold (the triangle
//! tests compare `t < t_max`), the bits fold only visits more boxes on the way.
//!
//! 1. *Order.* Non-negative floats (`+0` to `+∞`) order like their bits; a negative float
//!    (`−0` included) has negative bits, below every non-negative one. So the entry
//!    `t0 = max(near…, +0)` is the floating-point fold's, bit for bit (`max_ps(−0, +0)` is
//!    `+0`, the second operand, as `max(i32::MIN, 0)` is), and so is the exit
//!    `t1 = min(far…, t_max)` whenever its terms are all `≥ +0`. When a term is negative or
//!    `−0` the exit is such a term (perhaps not the most negative one: negative floats order
//!    reversed on their bits), and the floating-point exit is negative or a zero.
//! 2. *Widening.* For `x ≥ +0` the bits `x + 32` (the float 32 steps above `x`, or above
//!    `+∞`: only compared, never a float) are at least `fl(x·ROBUST_FAR)`'s: for a normal
//!    `x ∈ [2ᵉ, 2ᵉ⁺¹)` each step adds at least `2ᵉ⁻²³ > 2⁻²⁴·x`, so the float 32 steps up
//!    exceeds the exact `x·(1 + 32·2⁻²⁴) = x·ROBUST_FAR` and hence its rounding; for a
//!    subnormal or zero `x`, `x·ROBUST_FAR < x + 16·2⁻¹⁴⁹` rounds to at most 16 steps up; an
//!    infinite or overflowing product gives `+∞`, whose bits are below `x + 32`'s. So for
//!    `t1 ≥ +0` every lane that `t0 ≤ fl(t1·ROBUST_FAR)` keeps is kept, and item 3 of the
//!    FMA form's proof holds as it stands.
//! 3. *The lanes it drops.* With a negative term both folds drop the lane (`t0 ≥ +0`). What
//!    is left is a lane whose terms are `≥ +0` but for some `−0`: the bits fold drops it,
//!    the floating-point fold keeps it when `t0 = +0`. A far distance
//!    `fl(bound·inv − q_far) = −0` comes from an exact value that is negative (below 2⁻¹⁵⁰
//!    in magnitude) or from `−0 + −0` (`bound·inv = −0`, `q_far = +0`). In the first case
//!    the exact slab distance `bound·inv − o·inv ≤ bound·inv − q_far < 0`; in the second
//!    `o·inv ≥ q_far = +0`, and `o·inv = 0` would make `q_far = −e ≠ 0`, so
//!    `bound·inv − o·inv < 0` again. Either way the exact ray has left that slab before
//!    `t = 0` and enters no part of the box in `[0, t_max]`: the bits fold culls only boxes
//!    that the exact ray misses. (`t_max = −0` is such a case too: nothing lies in
//!    `(0, −0)`.)

use std::mem::MaybeUninit;

use prism_math::Ray;

/// The widening of the far slab distance: `1 + 16·2⁻²³`, above Ize's `1 + 2γ₃ ≈ 1 + 3·2⁻²³`
/// (see the module docs).
pub(crate) const ROBUST_FAR: f32 = 1.0 + 16.0 * f32::EPSILON;

const _: () =
    assert!(ROBUST_FAR > 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5));

/// The FMA form's widening of the exit distance on its bits: 32 steps of the last place, at
/// least [`ROBUST_FAR`]'s factor for every non-negative float (module docs, "The fold on the
/// bits").
pub(crate) const FAR_ULPS: i32 = 32;

const _: () = assert!(FAR_ULPS as f32 * (0.5 * f32::EPSILON) >= ROBUST_FAR - 1.0);

/// The relative part of the FMA form's origin term, `e = |p|·FMA_REL + FMA_ABS`: `4u = 2⁻²²`
/// (see the module docs, "The FMA form").
pub(crate) const FMA_REL: f32 = 2.0 * f32::EPSILON;
/// The absolute part of the origin term, `2⁻¹²⁶` (the smallest normal `f32`): covers the
/// rounding of `p` and of `|p|·FMA_REL` when they are subnormal.
pub(crate) const FMA_ABS: f32 = f32::MIN_POSITIVE;

/// The FMA form's per-axis terms `(q_near, q_far)` for the origin coordinate `o` and the
/// reciprocal direction `inv` (`fl(p ± e)`, `p = fl(o·inv)`): `q_near ≥ o·inv ≥ q_far` for
/// the exact product whenever both are finite (the module docs prove it). The AVX2 kernel
/// performs the same operations.
#[cfg(test)]
pub(crate) fn fma_terms(o: f32, inv: f32) -> (f32, f32) {
    let p = o * inv;
    let e = p.abs() * FMA_REL + FMA_ABS;
    (p + e, p - e)
}

/// A ray prepared for octant-ordered slab tests.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RayBox {
    pub origin: [f32; 3],
    pub inv_dir: [f32; 3],
    /// Per axis: 1 when the direction is negative (the ray enters through the `max` plane).
    pub neg: [usize; 3],
}

impl RayBox {
    #[inline]
    pub fn new(ray: &Ray) -> Self {
        let mut inv_dir = [0.0; 3];
        let mut neg = [0; 3];
        for k in 0..3 {
            let d = ray.dir[k];
            inv_dir[k] = 1.0 / d;
            neg[k] = usize::from(d.is_sign_negative());
        }
        Self {
            origin: ray.origin.to_array(),
            inv_dir,
            neg,
        }
    }

    /// The entry distance of the box `[min, max]` (clipped to `[0, t_max]`), or `None` when the
    /// ray misses it.
    #[inline]
    pub fn hit_box(&self, min: &[f32; 3], max: &[f32; 3], t_max: f32) -> Option<f32> {
        let mut t0 = 0.0f32;
        let mut t1 = t_max;
        for k in 0..3 {
            let (near, far) = if self.neg[k] == 1 {
                (max[k], min[k])
            } else {
                (min[k], max[k])
            };
            let tn = (near - self.origin[k]) * self.inv_dir[k];
            let tf = (far - self.origin[k]) * self.inv_dir[k];
            // A NaN `tn`/`tf` fails its comparison and is ignored (see the module docs); `t0`
            // and `t1` are never NaN (they start at 0 and the ray's `t_max`, never NaN, and
            // only ever take non-NaN values). So this is `t0.max(tn)`, `t1.min(tf)` up to the
            // sign of a zero (which no comparison sees), in one `maxss`/`minss` each instead
            // of `f32::max`/`min`'s NaN handling: the box test is most of a BVH2 traversal.
            if tn > t0 {
                t0 = tn;
            }
            if tf < t1 {
                t1 = tf;
            }
        }
        (t0 <= t1 * ROBUST_FAR).then_some(t0)
    }
}

/// A traversal stack entry: a node reference and the distance at which the ray enters it.
pub(crate) type Entry = (u32, f32);

/// The stack a traversal keeps its deferred subtrees on.
pub(crate) trait Stack {
    fn push(&mut self, e: Entry);
    fn pop(&mut self) -> Option<Entry>;
}

/// A fixed-capacity stack on the call stack, not initialised up front (a zeroed 1 KiB array
/// per ray would cost a measurable share of a ray's time). Used only when the tree's worst-case
/// stack need, computed at build time, fits in `N`.
pub(crate) struct InlineStack<const N: usize> {
    len: usize,
    items: [MaybeUninit<Entry>; N],
}

impl<const N: usize> InlineStack<N> {
    #[inline]
    pub fn new() -> Self {
        Self {
            len: 0,
            items: [const { MaybeUninit::uninit() }; N],
        }
    }
}

impl<const N: usize> Stack for InlineStack<N> {
    #[inline]
    fn push(&mut self, e: Entry) {
        // Bounds-checked: an overflow (a bug in the capacity computation) panics, never writes
        // out of bounds.
        self.items[self.len] = MaybeUninit::new(e);
        self.len += 1;
    }

    #[inline]
    fn pop(&mut self) -> Option<Entry> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: every slot below `len` was written by `push` (the only way `len` grows), and
        // `Entry` is `Copy`, so reading it out leaves nothing to drop.
        Some(unsafe { self.items[self.len].assume_init() })
    }
}

/// A heap stack, for trees too deep for [`InlineStack`] (pathological inputs only).
pub(crate) struct VecStack(pub Vec<Entry>);

impl Stack for VecStack {
    #[inline]
    fn push(&mut self, e: Entry) {
        self.0.push(e);
    }

    #[inline]
    fn pop(&mut self) -> Option<Entry> {
        self.0.pop()
    }
}

/// The capacity of the inline stacks; deeper trees use [`VecStack`].
pub(crate) const INLINE_STACK: usize = 128;

#[cfg(test)]
mod tests {
    use super::*;
    use prism_math::Vec3;

    /// `FAR_ULPS` steps above a non-negative float's bits are at least the bits of its
    /// `ROBUST_FAR` widening, for every exponent (subnormals, zero, the largest finite and
    /// `+∞` included), compared as the kernel compares them: as signed integers. And 31 steps
    /// would not do (the bound is tight at the top of a binade).
    #[test]
    fn far_ulps_widen_at_least_as_much_as_robust_far() {
        let mut bits = crate::test_rng::bits32(0xD1B5_4A32_D192_ED03u64);
        let mut tight = 0;
        for exponent in 0..=255u32 {
            for i in 0..400u32 {
                let mantissa = match i {
                    0 => 0,
                    1 => 1,
                    2 => 0x7F_FFFF,
                    _ => bits() & 0x7F_FFFF,
                };
                if exponent == 255 && mantissa != 0 {
                    continue;
                }
                let x = f32::from_bits(exponent << 23 | mantissa);
                let widened = (x * ROBUST_FAR).to_bits() as i32;
                let stepped = x.to_bits() as i32 + FAR_ULPS;
                assert!(stepped >= widened, "{x:e}");
                tight += u32::from(stepped - 1 < widened);
            }
        }
        assert!(tight > 100, "{tight}");
    }

    #[test]
    fn octant_slab_test() {
        let rb = RayBox::new(&Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z));
        assert_eq!(rb.hit_box(&[-1.0; 3], &[1.0; 3], f32::INFINITY), Some(4.0));
        assert_eq!(rb.hit_box(&[-1.0; 3], &[1.0; 3], 3.0), None);
        // The empty box always misses, whatever the ray's octant.
        for d in [Vec3::ONE, -Vec3::ONE, Vec3::X, -Vec3::Z] {
            let rb = RayBox::new(&Ray::new(Vec3::ZERO, d));
            assert_eq!(
                rb.hit_box(&[f32::INFINITY; 3], &[f32::NEG_INFINITY; 3], f32::INFINITY),
                None
            );
        }
        // A ray lying in a face plane of a box, with zero direction components, is inside.
        let rb = RayBox::new(&Ray::new(Vec3::new(1.0, 0.5, -5.0), Vec3::Z));
        assert_eq!(rb.hit_box(&[0.0; 3], &[1.0; 3], f32::INFINITY), Some(5.0));
        let rb = RayBox::new(&Ray::new(
            Vec3::new(1.0, 0.5, -5.0),
            Vec3::new(-0.0, 0.0, 1.0),
        ));
        assert_eq!(rb.hit_box(&[0.0; 3], &[1.0; 3], f32::INFINITY), Some(5.0));
        let rb = RayBox::new(&Ray::new(
            Vec3::new(0.0, 0.5, -5.0),
            Vec3::new(-0.0, 0.0, 1.0),
        ));
        assert_eq!(rb.hit_box(&[0.0; 3], &[1.0; 3], f32::INFINITY), Some(5.0));
        // A flat box is hit.
        let rb = RayBox::new(&Ray::new(
            Vec3::new(0.3, 0.2, -5.0),
            Vec3::new(0.01, 0.02, 1.0),
        ));
        assert!(
            rb.hit_box(&[0.0, 0.0, 0.0], &[1.0, 1.0, 0.0], f32::INFINITY)
                .is_some()
        );
    }

    /// The slab test as `f32::max`/`min` fold it, for comparison.
    fn hit_box_by_max_min(rb: &RayBox, min: &[f32; 3], max: &[f32; 3], t_max: f32) -> Option<f32> {
        let (mut t0, mut t1) = (0.0f32, t_max);
        for k in 0..3 {
            let (near, far) = if rb.neg[k] == 1 {
                (max[k], min[k])
            } else {
                (min[k], max[k])
            };
            t0 = t0.max((near - rb.origin[k]) * rb.inv_dir[k]);
            t1 = t1.min((far - rb.origin[k]) * rb.inv_dir[k]);
        }
        (t0 <= t1 * ROBUST_FAR).then_some(t0)
    }

    #[test]
    fn comparisons_fold_the_slabs_as_max_and_min_do() {
        // Coordinates from a small set, so that origins on face planes, zero and negative-zero
        // direction components, flat and empty boxes all come up often.
        let values = [-2.0f32, -1.0, -0.0, 0.0, 0.5, 1.0, 3.0];
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut pick = |n: usize| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 33) as usize % n
        };
        let mut hits = 0;
        for _ in 0..200_000 {
            let mut v = || values[pick(values.len())];
            let o = Vec3::new(v(), v(), v());
            let d = Vec3::new(v(), v(), v());
            let (a, b) = ([v(), v(), v()], [v(), v(), v()]);
            let t_max = [f32::INFINITY, 0.5, 2.0, 4.0][pick(4)];
            let rb = RayBox::new(&Ray::new(o, d));
            let got = rb.hit_box(&a, &b, t_max);
            let want = hit_box_by_max_min(&rb, &a, &b, t_max);
            // Equal, up to the sign of a zero entry distance.
            assert_eq!(
                got.map(|t| t + 0.0),
                want.map(|t| t + 0.0),
                "{o:?} {d:?} {a:?} {b:?}"
            );
            hits += got.is_some() as u32;
        }
        assert!(hits > 2_000, "{hits}");
    }

    #[test]
    fn stacks_are_lifo() {
        let mut s = InlineStack::<4>::new();
        s.push((1, 1.0));
        s.push((2, 2.0));
        assert_eq!(s.pop(), Some((2, 2.0)));
        assert_eq!(s.pop(), Some((1, 1.0)));
        assert_eq!(s.pop(), None);
        let mut v = VecStack(Vec::new());
        v.push((3, 0.5));
        assert_eq!(v.pop(), Some((3, 0.5)));
        assert_eq!(v.pop(), None);
    }
}
