//! Four `f32` lanes: SSE2 on x86-64, plain arrays elsewhere; what the small-scene kernels
//! of the CPU core need (`prism-cpu`'s flat top level tests four spheres at once).
//!
//! Every operation is the IEEE operation of each lane, as the scalar code would do it, so a
//! lane computes the same bits as the scalar expression written the same way.
//!
//! Soundness of the `unsafe` here: the SSE2 intrinsics are `unsafe` only for their
//! `#[target_feature(enable = "sse2")]`, and SSE2 is part of the x86-64 baseline (every
//! x86-64 CPU has it, every x86-64 Rust target enables it); none of the intrinsics used reads
//! or writes memory. The `sse!` macro wraps each call with that argument.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Calls SSE2 intrinsics.
#[cfg(target_arch = "x86_64")]
macro_rules! sse {
    ($($body:tt)*) => {
        // SAFETY: SSE2 is always present on x86-64 and the intrinsics touch no memory (see
        // the module docs).
        unsafe { $($body)* }
    };
}

/// Four `f32` lanes.
#[derive(Clone, Copy, Debug)]
pub struct F32x4(
    #[cfg(target_arch = "x86_64")] __m128,
    #[cfg(not(target_arch = "x86_64"))] [f32; 4],
);

/// A lane mask from a comparison: all bits set in a lane where it holds.
#[derive(Clone, Copy, Debug)]
pub struct Mask4(F32x4);

#[cfg(target_arch = "x86_64")]
impl F32x4 {
    /// The lanes `v[0..4]`.
    #[inline(always)]
    pub fn new(v: [f32; 4]) -> Self {
        sse!(Self(_mm_setr_ps(v[0], v[1], v[2], v[3])))
    }
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: f32) -> Self {
        sse!(Self(_mm_set1_ps(x)))
    }
    /// The 4×4 transpose of `rows`: lane `j` of result `i` is lane `i` of `rows[j]`
    /// (`_MM_TRANSPOSE4_PS`: moves only, no arithmetic).
    #[inline(always)]
    pub fn transpose(rows: [Self; 4]) -> [Self; 4] {
        sse!(
            let [a, b, c, d] = rows.map(|r| r.0);
            let (ab_lo, ab_hi) = (_mm_unpacklo_ps(a, b), _mm_unpackhi_ps(a, b));
            let (cd_lo, cd_hi) = (_mm_unpacklo_ps(c, d), _mm_unpackhi_ps(c, d));
            [
                Self(_mm_movelh_ps(ab_lo, cd_lo)),
                Self(_mm_movehl_ps(cd_lo, ab_lo)),
                Self(_mm_movelh_ps(ab_hi, cd_hi)),
                Self(_mm_movehl_ps(cd_hi, ab_hi)),
            ]
        )
    }
    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f32; 4] {
        sse!(
            let lane = |v: __m128| _mm_cvtss_f32(v);
            [
                lane(self.0),
                lane(_mm_shuffle_ps::<0b01>(self.0, self.0)),
                lane(_mm_shuffle_ps::<0b10>(self.0, self.0)),
                lane(_mm_shuffle_ps::<0b11>(self.0, self.0)),
            ]
        )
    }
    /// Lane-wise square root.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        sse!(Self(_mm_sqrt_ps(self.0)))
    }
    /// Lane-wise `1.0` with the sign of `a`: [`f32::signum`] for every non-NaN lane.
    #[inline(always)]
    pub fn signum(self) -> Self {
        sse!(
            let sign = _mm_and_ps(self.0, _mm_set1_ps(-0.0));
            Self(_mm_or_ps(sign, _mm_set1_ps(1.0)))
        )
    }
    /// Lane-wise `a > b` (false where either is NaN).
    #[inline(always)]
    pub fn gt(self, b: Self) -> Mask4 {
        sse!(Mask4(Self(_mm_cmpgt_ps(self.0, b.0))))
    }
    /// Lane-wise `a < b` (false where either is NaN).
    #[inline(always)]
    pub fn lt(self, b: Self) -> Mask4 {
        sse!(Mask4(Self(_mm_cmplt_ps(self.0, b.0))))
    }
    /// Lane-wise `a ≥ b` (false where either is NaN).
    #[inline(always)]
    pub fn ge(self, b: Self) -> Mask4 {
        sse!(Mask4(Self(_mm_cmpge_ps(self.0, b.0))))
    }
    /// Lane-wise `a == b` (false where either is NaN; `−0 == +0`).
    #[inline(always)]
    pub fn eq(self, b: Self) -> Mask4 {
        sse!(Mask4(Self(_mm_cmpeq_ps(self.0, b.0))))
    }
    /// Per lane `if a > b { a } else { b }` (`maxps`): a NaN lane of `a` gives `b`'s lane,
    /// as the scalar `if x > acc { acc = x }` of a running maximum ignores a NaN `x`.
    #[inline(always)]
    pub fn greater_or(self, b: Self) -> Self {
        sse!(Self(_mm_max_ps(self.0, b.0)))
    }
    /// Per lane `if a < b { a } else { b }` (`minps`): a NaN lane of `a` gives `b`'s lane.
    #[inline(always)]
    pub fn less_or(self, b: Self) -> Self {
        sse!(Self(_mm_min_ps(self.0, b.0)))
    }
    /// The largest lane (no lane may be NaN; of `+0` and `−0` either may come back).
    #[inline(always)]
    pub fn max_element(self) -> f32 {
        sse!(
            let v = self.0;
            let m = _mm_max_ps(v, _mm_shuffle_ps::<0b10_11_00_01>(v, v));
            let m = _mm_max_ps(m, _mm_shuffle_ps::<0b01_00_11_10>(m, m));
            _mm_cvtss_f32(m)
        )
    }
    /// The smallest lane (no lane may be NaN; of `+0` and `−0` either may come back).
    #[inline(always)]
    pub fn min_element(self) -> f32 {
        sse!(
            let v = self.0;
            let m = _mm_min_ps(v, _mm_shuffle_ps::<0b10_11_00_01>(v, v));
            let m = _mm_min_ps(m, _mm_shuffle_ps::<0b01_00_11_10>(m, m));
            _mm_cvtss_f32(m)
        )
    }
    /// Lane-wise absolute value (the sign bit cleared, as [`f32::abs`]).
    #[inline(always)]
    pub fn abs(self) -> Self {
        sse!(Self(_mm_andnot_ps(_mm_set1_ps(-0.0), self.0)))
    }
    /// Per lane the float whose bit pattern is that of `self` plus `steps` truncated toward
    /// zero (`steps as i32`; NaN counts as 0), added as two's-complement integers, wrapping.
    /// `steps` must lie within `±2³¹` (`cvttps2dq` gives `i32::MIN` beyond, where `as i32`
    /// saturates).
    #[inline(always)]
    pub fn add_ulps(self, steps: Self) -> Self {
        sse!(
            let steps = _mm_and_ps(steps.0, _mm_cmpord_ps(steps.0, steps.0));
            let bits = _mm_add_epi32(_mm_castps_si128(self.0), _mm_cvttps_epi32(steps));
            Self(_mm_castsi128_ps(bits))
        )
    }
    /// The lanes whose sign bit is set ([`f32::is_sign_negative`]: `−0` and negative NaNs
    /// included).
    #[inline(always)]
    pub fn sign_mask(self) -> Mask4 {
        sse!(Mask4(Self(_mm_castsi128_ps(_mm_srai_epi32::<31>(
            _mm_castps_si128(self.0)
        )))))
    }
    /// The smallest lane and the first lane that holds it (no lane may be NaN).
    #[inline(always)]
    pub fn min_lane(self) -> (f32, usize) {
        sse!(
            let v = self.0;
            let m = _mm_min_ps(v, _mm_shuffle_ps::<0b10_11_00_01>(v, v));
            let m = _mm_min_ps(m, _mm_shuffle_ps::<0b01_00_11_10>(m, m));
            let first = _mm_movemask_ps(_mm_cmpeq_ps(v, m)).trailing_zeros() as usize;
            (_mm_cvtss_f32(m), first.min(3))
        )
    }
}

#[cfg(target_arch = "x86_64")]
impl Mask4 {
    /// Lane-wise and.
    #[inline(always)]
    pub fn and(self, b: Self) -> Self {
        sse!(Self(F32x4(_mm_and_ps(self.0.0, b.0.0))))
    }
    /// Lane-wise or.
    #[inline(always)]
    pub fn or(self, b: Self) -> Self {
        sse!(Self(F32x4(_mm_or_ps(self.0.0, b.0.0))))
    }
    /// Lane-wise `a and not b`.
    #[inline(always)]
    pub fn and_not(self, b: Self) -> Self {
        sse!(Self(F32x4(_mm_andnot_ps(b.0.0, self.0.0))))
    }
    /// Per lane, `a` where the mask holds, else `b`: one `blendvps` where the build has
    /// SSE4.1 (a mask lane is all ones or all zeros, so its sign bit, which `blendvps`
    /// reads, picks as the whole lane does), else `(m & a) | (!m & b)`.
    #[inline(always)]
    pub fn select(self, a: F32x4, b: F32x4) -> F32x4 {
        #[cfg(target_feature = "sse4.1")]
        // SAFETY: SSE4.1 is enabled for the whole build (the `cfg`), and `blendvps` touches no
        // memory.
        return unsafe { F32x4(_mm_blendv_ps(b.0, a.0, self.0.0)) };
        #[cfg(not(target_feature = "sse4.1"))]
        sse!(
            let m = self.0.0;
            F32x4(_mm_or_ps(_mm_and_ps(m, a.0), _mm_andnot_ps(m, b.0)))
        )
    }
    /// Whether the mask holds in some lane.
    #[inline(always)]
    pub fn any(self) -> bool {
        sse!(_mm_movemask_ps(self.0.0) != 0)
    }
    /// Bit `i` set where the mask holds in lane `i` (`movmskps`).
    #[inline(always)]
    pub fn bitmask(self) -> u32 {
        sse!(_mm_movemask_ps(self.0.0) as u32)
    }
    /// The mask that holds in lane `i` where bit `i` of `bits` is set (the inverse of
    /// [`Mask4::bitmask`]; higher bits are ignored).
    #[inline(always)]
    pub fn from_bitmask(bits: u32) -> Self {
        sse!(
            let lane_bits = _mm_setr_epi32(1, 2, 4, 8);
            let set = _mm_and_si128(_mm_set1_epi32(bits as i32), lane_bits);
            Self(F32x4(_mm_castsi128_ps(_mm_cmpeq_epi32(set, lane_bits))))
        )
    }
    /// The mask that holds in lane `i` where `b[i]` is true: the four bytes loaded as one
    /// word, widened to lanes and compared with 0.
    #[inline(always)]
    pub fn from_bools(b: &[bool; 4]) -> Self {
        let word = i32::from_le_bytes(b.map(u8::from));
        sse!(
            let bytes = _mm_cvtsi32_si128(word);
            let zero = _mm_setzero_si128();
            let lanes = _mm_unpacklo_epi16(_mm_unpacklo_epi8(bytes, zero), zero);
            Self(F32x4(_mm_castsi128_ps(_mm_cmpgt_epi32(lanes, zero))))
        )
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl F32x4 {
    /// The lanes `v[0..4]`.
    #[inline(always)]
    pub fn new(v: [f32; 4]) -> Self {
        Self(v)
    }
    /// The 4×4 transpose of `rows`: lane `j` of result `i` is lane `i` of `rows[j]`.
    #[inline(always)]
    pub fn transpose(rows: [Self; 4]) -> [Self; 4] {
        std::array::from_fn(|i| Self(std::array::from_fn(|j| rows[j].0[i])))
    }
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: f32) -> Self {
        Self([x; 4])
    }
    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f32; 4] {
        self.0
    }
    /// Lane-wise square root.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        Self(self.0.map(f32::sqrt))
    }
    /// Lane-wise `1.0` with the sign of `a`: [`f32::signum`] for every non-NaN lane.
    #[inline(always)]
    pub fn signum(self) -> Self {
        Self(self.0.map(|x| 1.0f32.copysign(x)))
    }
    #[inline(always)]
    fn cmp(self, b: Self, f: impl Fn(f32, f32) -> bool) -> Mask4 {
        Mask4(Self(std::array::from_fn(|i| {
            f32::from_bits(if f(self.0[i], b.0[i]) { u32::MAX } else { 0 })
        })))
    }
    /// Lane-wise `a > b` (false where either is NaN).
    #[inline(always)]
    pub fn gt(self, b: Self) -> Mask4 {
        self.cmp(b, |x, y| x > y)
    }
    /// Lane-wise `a < b` (false where either is NaN).
    #[inline(always)]
    pub fn lt(self, b: Self) -> Mask4 {
        self.cmp(b, |x, y| x < y)
    }
    /// Lane-wise `a ≥ b` (false where either is NaN).
    #[inline(always)]
    pub fn ge(self, b: Self) -> Mask4 {
        self.cmp(b, |x, y| x >= y)
    }
    /// Lane-wise `a == b` (false where either is NaN; `−0 == +0`).
    #[inline(always)]
    pub fn eq(self, b: Self) -> Mask4 {
        self.cmp(b, |x, y| x == y)
    }
    /// Per lane `if a > b { a } else { b }`: a NaN lane of `a` gives `b`'s lane, as the
    /// scalar `if x > acc { acc = x }` of a running maximum ignores a NaN `x`.
    #[inline(always)]
    pub fn greater_or(self, b: Self) -> Self {
        Self(std::array::from_fn(|i| {
            if self.0[i] > b.0[i] {
                self.0[i]
            } else {
                b.0[i]
            }
        }))
    }
    /// Per lane `if a < b { a } else { b }`: a NaN lane of `a` gives `b`'s lane.
    #[inline(always)]
    pub fn less_or(self, b: Self) -> Self {
        Self(std::array::from_fn(|i| {
            if self.0[i] < b.0[i] {
                self.0[i]
            } else {
                b.0[i]
            }
        }))
    }
    /// The largest lane (no lane may be NaN; of `+0` and `−0` either may come back).
    #[inline(always)]
    pub fn max_element(self) -> f32 {
        self.0
            .into_iter()
            .fold(f32::NEG_INFINITY, |m, x| if x > m { x } else { m })
    }
    /// The smallest lane (no lane may be NaN; of `+0` and `−0` either may come back).
    #[inline(always)]
    pub fn min_element(self) -> f32 {
        self.0
            .into_iter()
            .fold(f32::INFINITY, |m, x| if x < m { x } else { m })
    }
    /// Lane-wise absolute value (the sign bit cleared, as [`f32::abs`]).
    #[inline(always)]
    pub fn abs(self) -> Self {
        Self(self.0.map(f32::abs))
    }
    /// Per lane the float whose bit pattern is that of `self` plus `steps` truncated toward
    /// zero (`steps as i32`; NaN counts as 0), added as two's-complement integers, wrapping.
    /// `steps` must lie within `±2³¹`.
    #[inline(always)]
    pub fn add_ulps(self, steps: Self) -> Self {
        Self(std::array::from_fn(|i| {
            f32::from_bits((self.0[i].to_bits() as i32).wrapping_add(steps.0[i] as i32) as u32)
        }))
    }
    /// The lanes whose sign bit is set ([`f32::is_sign_negative`]: `−0` and negative NaNs
    /// included).
    #[inline(always)]
    pub fn sign_mask(self) -> Mask4 {
        self.cmp(self, |x, _| x.is_sign_negative())
    }
    /// The smallest lane and the first lane that holds it (no lane may be NaN).
    #[inline(always)]
    pub fn min_lane(self) -> (f32, usize) {
        let mut best = (self.0[0], 0);
        for (i, &x) in self.0.iter().enumerate().skip(1) {
            if x < best.0 {
                best = (x, i);
            }
        }
        best
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl Mask4 {
    #[inline(always)]
    fn bits(self) -> [u32; 4] {
        self.0.0.map(f32::to_bits)
    }
    #[inline(always)]
    fn from_bits(b: [u32; 4]) -> Self {
        Self(F32x4(b.map(f32::from_bits)))
    }
    /// Lane-wise and.
    #[inline(always)]
    pub fn and(self, b: Self) -> Self {
        let (x, y) = (self.bits(), b.bits());
        Self::from_bits(std::array::from_fn(|i| x[i] & y[i]))
    }
    /// Lane-wise or.
    #[inline(always)]
    pub fn or(self, b: Self) -> Self {
        let (x, y) = (self.bits(), b.bits());
        Self::from_bits(std::array::from_fn(|i| x[i] | y[i]))
    }
    /// Lane-wise `a and not b`.
    #[inline(always)]
    pub fn and_not(self, b: Self) -> Self {
        let (x, y) = (self.bits(), b.bits());
        Self::from_bits(std::array::from_fn(|i| x[i] & !y[i]))
    }
    /// Per lane, `a` where the mask holds, else `b`.
    #[inline(always)]
    pub fn select(self, a: F32x4, b: F32x4) -> F32x4 {
        let m = self.bits();
        F32x4(std::array::from_fn(
            |i| if m[i] != 0 { a.0[i] } else { b.0[i] },
        ))
    }
    /// Whether the mask holds in some lane.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.bits().iter().any(|&b| b != 0)
    }
    /// The mask that holds in lane `i` where bit `i` of `bits` is set (the inverse of
    /// [`Mask4::bitmask`]; higher bits are ignored).
    #[inline(always)]
    pub fn from_bitmask(bits: u32) -> Self {
        Self::from_bits(std::array::from_fn(|i| {
            if bits >> i & 1 != 0 { u32::MAX } else { 0 }
        }))
    }
    /// The mask that holds in lane `i` where `b[i]` is true.
    #[inline(always)]
    pub fn from_bools(b: &[bool; 4]) -> Self {
        Self::from_bits(b.map(|b| if b { u32::MAX } else { 0 }))
    }
    /// Bit `i` set where the mask holds in lane `i`.
    #[inline(always)]
    pub fn bitmask(self) -> u32 {
        self.bits()
            .iter()
            .enumerate()
            .fold(0, |m, (i, &b)| m | u32::from(b != 0) << i)
    }
}

/// Lane-wise IEEE arithmetic, `+ − · /` and negation.
macro_rules! lane_op {
    ($trait:ident, $method:ident, $intrinsic:ident, $op:tt) => {
        impl std::ops::$trait for F32x4 {
            type Output = Self;
            #[inline(always)]
            fn $method(self, b: Self) -> Self {
                #[cfg(target_arch = "x86_64")]
                {
                    sse!(Self($intrinsic(self.0, b.0)))
                }
                #[cfg(not(target_arch = "x86_64"))]
                {
                    Self(std::array::from_fn(|i| self.0[i] $op b.0[i]))
                }
            }
        }
    };
}

lane_op!(Add, add, _mm_add_ps, +);
lane_op!(Sub, sub, _mm_sub_ps, -);
lane_op!(Mul, mul, _mm_mul_ps, *);
lane_op!(Div, div, _mm_div_ps, /);

impl std::ops::Neg for F32x4 {
    type Output = Self;
    /// Lane-wise `−a` (the sign bit flipped, as scalar negation).
    #[inline(always)]
    fn neg(self) -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            sse!(Self(_mm_xor_ps(self.0, _mm_set1_ps(-0.0))))
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            Self(self.0.map(|x| -x))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transpose_swaps_rows_and_lanes() {
        let rows: [F32x4; 4] =
            std::array::from_fn(|j| F32x4::new(std::array::from_fn(|i| (10 * j + i) as f32)));
        let columns = F32x4::transpose(rows);
        for (i, column) in columns.iter().enumerate() {
            let want: [f32; 4] = std::array::from_fn(|j| (10 * j + i) as f32);
            assert_eq!(column.to_array(), want);
        }
        let back = F32x4::transpose(columns).map(F32x4::to_array);
        assert_eq!(back, rows.map(F32x4::to_array));
    }

    /// Lane-wise results equal the scalar operations bit for bit, NaN and signed zeros
    /// included where the operation is defined for them.
    /// `select` takes whole lanes, payloads and signs included, for every mask (the
    /// `blendvps` form where the build has SSE4.1, else and/and-not/or).
    #[test]
    fn select_takes_whole_lanes_for_every_mask() {
        let a = [f32::NAN, -0.0, 1.0, f32::NEG_INFINITY];
        let b = [2.0, 0.0, -f32::NAN, 3.0e-39];
        for bits in 0..16u32 {
            let picked = Mask4::from_bitmask(bits).select(F32x4::new(a), F32x4::new(b));
            let want: [u32; 4] =
                std::array::from_fn(|i| if bits >> i & 1 != 0 { a[i] } else { b[i] }.to_bits());
            assert_eq!(picked.to_array().map(f32::to_bits), want, "mask {bits:04b}");
        }
        // Masks made by comparisons, as the kernels make them.
        let x = F32x4::new([1.0, f32::NAN, -3.0, 0.0]);
        let m = x.gt(F32x4::splat(0.0)).or(x.eq(F32x4::splat(-0.0)));
        let picked = m.select(F32x4::new(a), F32x4::new(b)).to_array();
        assert_eq!(
            picked.map(f32::to_bits),
            [a[0], b[1], b[2], a[3]].map(f32::to_bits)
        );
    }

    #[test]
    fn lanes_compute_what_scalars_compute() {
        let xs = [1.5f32, -0.0, 3.0e-39, -7.25];
        let ys = [0.1f32, 2.0, -4.0, f32::INFINITY];
        let (a, b) = (F32x4::new(xs), F32x4::new(ys));
        let bits = |v: F32x4| v.to_array().map(f32::to_bits);
        let each = |f: fn(f32, f32) -> f32| {
            std::array::from_fn::<u32, 4, _>(|i| f(xs[i], ys[i]).to_bits())
        };
        assert_eq!(bits(a + b), each(|x, y| x + y));
        assert_eq!(bits(a - b), each(|x, y| x - y));
        assert_eq!(bits(a * b), each(|x, y| x * y));
        assert_eq!(bits(a / b), each(|x, y| x / y));
        assert_eq!(bits(b.sqrt()), ys.map(|y| y.sqrt().to_bits()));
        assert_eq!(bits(-a), xs.map(|x| (-x).to_bits()));
        assert_eq!(bits(a.signum()), xs.map(|x| x.signum().to_bits()));
        let m = a.gt(b).or(a.lt(F32x4::splat(-1.0)));
        let picked = m.select(a, b).to_array();
        for i in 0..4 {
            let want = if xs[i] > ys[i] || xs[i] < -1.0 {
                xs[i]
            } else {
                ys[i]
            };
            assert_eq!(picked[i].to_bits(), want.to_bits());
        }
        assert!(!a.ge(b).and(a.lt(b)).any());
        assert!(!a.gt(b).and_not(a.gt(b)).any());
        assert!(a.gt(b).and_not(a.lt(b)).any());
        assert_eq!(F32x4::new([3.0, 1.0, 2.0, 1.0]).min_lane(), (1.0, 1));
        // `eq`: NaN equals nothing, the two zeros each other; `bitmask`: lane i is bit i.
        let z = F32x4::new([0.0, -0.0, f32::NAN, 1.0]);
        assert_eq!(z.eq(F32x4::splat(0.0)).bitmask(), 0b0011);
        assert_eq!(z.eq(z).bitmask(), 0b1011);
        assert_eq!(a.gt(b).bitmask(), 0b0101);
        for bits in 0..16 {
            assert_eq!(Mask4::from_bitmask(bits).bitmask(), bits);
            let bools = std::array::from_fn(|i| bits >> i & 1 != 0);
            let from_bools = Mask4::from_bools(&bools);
            assert_eq!(from_bools.bitmask(), bits);
            // Whole lanes, as `select` needs them.
            let ones = from_bools.select(F32x4::splat(f32::from_bits(u32::MAX)), F32x4::splat(0.0));
            let want = bools.map(|b| if b { u32::MAX } else { 0 });
            assert_eq!(ones.to_array().map(f32::to_bits), want);
        }
        assert_eq!(F32x4::new([5.0, 5.0, 5.0, 4.0]).min_lane(), (4.0, 3));
        let nan = F32x4::new([f32::NAN, 2.0, -1.0, f32::NAN]);
        let acc = F32x4::new([0.5, 1.0, 0.0, -3.0]);
        assert_eq!(
            bits(nan.greater_or(acc)),
            [0.5f32, 2.0, 0.0, -3.0].map(f32::to_bits)
        );
        assert_eq!(
            bits(nan.less_or(acc)),
            [0.5f32, 1.0, -1.0, -3.0].map(f32::to_bits)
        );
        assert_eq!(F32x4::new([1.0, 7.0, -2.0, 3.0]).max_element(), 7.0);
        assert_eq!(F32x4::new([1.0, 7.0, -2.0, 3.0]).min_element(), -2.0);
        let signs = F32x4::new([-0.0, 0.0, -5.0, f32::INFINITY]).sign_mask();
        let picked = signs
            .select(F32x4::splat(1.0), F32x4::splat(0.0))
            .to_array();
        assert_eq!(picked, [1.0, 0.0, 1.0, 0.0]);
        let a4 = F32x4::new([-2.5, 0.0, -0.0, 7.0]);
        assert_eq!(bits(a4.abs()), [2.5f32, 0.0, 0.0, 7.0].map(f32::to_bits));
        let steps = F32x4::new([3.9, -2.9, f32::NAN, -256.0]);
        let want: [u32; 4] = std::array::from_fn(|i| {
            let (x, s) = (a4.to_array()[i], steps.to_array()[i]);
            (x.to_bits() as i32).wrapping_add(s as i32) as u32
        });
        assert_eq!(bits(a4.add_ulps(steps)), want);
    }
}
