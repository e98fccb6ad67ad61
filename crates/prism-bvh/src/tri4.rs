//! Triangles in groups of four, laid out for a 4-wide watertight kernel.
//!
//! ## Layout ([`Tri4`], 144 bytes, 16-byte aligned)
//!
//! Nine rows of four `f32`, one lane per triangle: `v0.x, v0.y, v0.z, v1.x, v1.y, v1.z, v2.x,
//! v2.y, v2.z` (row `3·vertex + axis`, bytes `16·row .. 16·row + 16`). The kernel picks the
//! rows of the ray's permuted axes by index, so the per-ray axis permutation of the watertight
//! test costs nothing per triangle. A group with fewer than four triangles repeats its last
//! triangle in the spare lanes (a repeat hits at exactly the same `t` as the original and
//! carries the same primitive index, so it changes no answer). The caller's triangle indices
//! of a group's lanes are kept apart, in a `[u32; 4]` per group, read only for a hit.
//!
//! The SIMD kernel evaluates exactly the operations of [`intersect_triangle`], in the same
//! order, with IEEE `mul`, `sub`, `add` and `div` (no FMA, no approximate reciprocal), so it
//! returns bit-identical `t`, `b1` and `b2`. Where a lane's edge function is exactly zero the
//! scalar kernel would redo the edge functions in `f64`; the SIMD kernel then hands the whole
//! group to the scalar kernel.

use crate::triangle::{WatertightRay, intersect_triangle};
use crate::triangle_bvh::Triangle;

/// Four triangles, structure of arrays; see the [module docs](self).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub struct Tri4 {
    /// Row `3·vertex + axis`, lane = triangle.
    pub v: [[f32; 4]; 9],
}

const _: () = assert!(size_of::<Tri4>() == 144);

impl Tri4 {
    /// Packs one to four triangles, repeating the last one in spare lanes.
    pub fn pack(tris: &[Triangle]) -> Self {
        assert!(
            (1..=4).contains(&tris.len()),
            "a Tri4 holds 1 to 4 triangles"
        );
        let mut v = [[0.0; 4]; 9];
        for lane in 0..4 {
            let t = &tris[lane.min(tris.len() - 1)];
            for (vi, p) in t.iter().enumerate() {
                for axis in 0..3 {
                    v[3 * vi + axis][lane] = p[axis];
                }
            }
        }
        Self { v }
    }

    /// The triangle in `lane`.
    pub fn triangle(&self, lane: usize) -> Triangle {
        let p = |vi: usize| {
            prism_math::Vec3::new(
                self.v[3 * vi][lane],
                self.v[3 * vi + 1][lane],
                self.v[3 * vi + 2][lane],
            )
        };
        [p(0), p(1), p(2)]
    }
}

/// The closest hit in a group: `(lane, t, b1, b2)`.
pub(crate) type LaneHit = (usize, f32, f32, f32);

/// Scalar kernel: each lane through [`intersect_triangle`]; ties go to the lowest lane.
#[inline]
pub(crate) fn closest_scalar(g: &Tri4, ray: &WatertightRay, t_max: f32) -> Option<LaneHit> {
    let mut best: Option<LaneHit> = None;
    let mut t_max = t_max;
    for lane in 0..4 {
        let [v0, v1, v2] = g.triangle(lane);
        if let Some(h) = intersect_triangle(ray, t_max, v0, v1, v2) {
            t_max = h.t;
            best = Some((lane, h.t, h.b1, h.b2));
        }
    }
    best
}

/// Scalar any-hit over a group.
#[inline]
pub(crate) fn any_scalar(g: &Tri4, ray: &WatertightRay, t_max: f32) -> bool {
    (0..4).any(|lane| {
        let [v0, v1, v2] = g.triangle(lane);
        intersect_triangle(ray, t_max, v0, v1, v2).is_some()
    })
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod sse {
    //! The 4-wide kernel in SSE (compiled within AVX2 functions, so VEX-encoded).
    use std::arch::x86_64::*;

    use super::{LaneHit, Tri4, any_scalar, closest_scalar};
    use prism_math::Ray;

    use crate::triangle::{AXES, Axis, WatertightRay};

    /// The byte offset of an axis's row within the three rows of one vertex of a [`Tri4`]
    /// (16 bytes a row): the row of axis `k` of vertex `vi` starts at byte `48·vi + 16·k`.
    /// An enum, so that every value is in range by its type and the group test adds it to the
    /// group's address with no clamp, no shift and no bounds check.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    #[repr(u8)]
    pub(crate) enum RowOffset {
        /// Axis x.
        X = 0,
        /// Axis y.
        Y = 16,
        /// Axis z.
        Z = 32,
    }

    impl RowOffset {
        /// The row offset of `axis`.
        #[inline]
        pub const fn of(axis: Axis) -> Self {
            match axis {
                Axis::X => Self::X,
                Axis::Y => Self::Y,
                Axis::Z => Self::Z,
            }
        }
    }

    /// The ray of the watertight test broadcast to four lanes.
    #[derive(Clone, Copy)]
    pub(crate) struct Ray4 {
        pub ray: WatertightRay,
        /// The origin's permuted coordinates negated: `row + (−o)` is exactly `row − o`
        /// (IEEE 754 defines `x − y` as `x + (−y)`), and the addition commutes, so the group
        /// test reads each vertex row as a memory operand of the addition instead of loading
        /// it first.
        neg_o: [__m128; 3],
        sx: __m128,
        sy: __m128,
        sz: __m128,
        /// The rows of the axes `kx`, `ky`, `kz`.
        rows: [RowOffset; 3],
    }

    impl Ray4 {
        /// The ray broadcast.
        #[inline]
        #[target_feature(enable = "avx2")]
        pub fn new(ray: &WatertightRay) -> Self {
            let neg_o = (-ray.origin).to_array();
            Self {
                ray: *ray,
                neg_o: [
                    _mm_set1_ps(neg_o[ray.kx as usize]),
                    _mm_set1_ps(neg_o[ray.ky as usize]),
                    _mm_set1_ps(neg_o[ray.kz as usize]),
                ],
                sx: _mm_set1_ps(ray.sx),
                sy: _mm_set1_ps(ray.sy),
                sz: _mm_set1_ps(ray.sz),
                rows: [
                    RowOffset::of(ray.kx),
                    RowOffset::of(ray.ky),
                    RowOffset::of(ray.kz),
                ],
            }
        }
    }

    /// One case of [`crate::triangle::AXES`] ready for [`Ray4::from_ray`]: the lane indices
    /// `kx, ky, kz, 3` for `vpermilps` (`_mm_permutevar_ps`: a vector
    /// `(a[kx], a[ky], a[kz], a[3])` in one instruction, where [`WatertightRay::new`] indexes
    /// arrays in memory), the axes, and their rows (copied as they are, not shifted per ray).
    #[repr(C, align(16))]
    struct Prep {
        perm: [i32; 4],
        axes: [Axis; 3],
        rows: [RowOffset; 3],
    }

    /// The [`Prep`] of each case of [`crate::triangle::AXES`].
    static PREP: [Prep; 64] = {
        let mut table = [const {
            Prep {
                perm: [0; 4],
                axes: [Axis::X; 3],
                rows: [RowOffset::X; 3],
            }
        }; 64];
        let mut case = 0;
        while case < 64 {
            let [kx, ky, kz] = AXES[case];
            table[case] = Prep {
                perm: [kx as i32, ky as i32, kz as i32, 3],
                axes: [kx, ky, kz],
                rows: [RowOffset::of(kx), RowOffset::of(ky), RowOffset::of(kz)],
            };
            case += 1;
        }
        table
    };

    impl Ray4 {
        /// `Ray4::new(&WatertightRay::new(ray))`, bit for bit (test
        /// `ray4_from_ray_is_the_two_step_preparation`), with the permutation done in
        /// registers: the case of [`WatertightRay::new`] from the same two compares, the
        /// direction and the negated origin permuted by one `vpermilps` each
        /// ([`PREP`]), the same one division `(d[kx], d[ky], 1, 1) / d[kz]`, and the
        /// broadcasts taken from lanes. `ray.dir` must be non-zero, as for
        /// [`WatertightRay::new`].
        #[inline]
        #[target_feature(enable = "avx2")]
        pub fn from_ray(ray: &Ray) -> Self {
            // The fourth lane 1, as in `kernel8`'s `inv_dir` (one vector for both): it
            // compares false in both compares below, as `WatertightRay::new`'s 0 does, and
            // the permutes never select it.
            let d = _mm_setr_ps(ray.dir.x, ray.dir.y, ray.dir.z, 1.0);
            let o = _mm_setr_ps(ray.origin.x, ray.origin.y, ray.origin.z, 0.0);
            // `WatertightRay::new`'s compares: `|d|.xxyw > |d|.yzzw` and `d < 0`.
            let a = _mm_andnot_ps(_mm_set1_ps(-0.0), d);
            let greater = _mm_cmpgt_ps(
                _mm_permute_ps::<0b11_01_00_00>(a),
                _mm_permute_ps::<0b11_10_10_01>(a),
            );
            let negative = _mm_cmplt_ps(d, _mm_setzero_ps());
            let case = (_mm_movemask_ps(greater) | _mm_movemask_ps(negative) << 3) as usize & 63;
            let prep = &PREP[case];
            let [kx, ky, kz] = prep.axes;
            // SAFETY: `prep.perm` is a readable, 16-byte aligned `[i32; 4]` (`Prep`'s first
            // field, `repr(C, align(16))`).
            let perm = unsafe { _mm_load_si128(prep.perm.as_ptr().cast()) };
            // `(d[kx], d[ky], d[kz], 0)`; then `(d[kx], d[ky], 1, 1) / d[kz]`: the lanes of
            // `WatertightRay::new`'s division, the same operands.
            let dp = _mm_permutevar_ps(d, perm);
            let s = _mm_div_ps(
                _mm_blend_ps::<0b1100>(dp, _mm_set1_ps(1.0)),
                _mm_permute_ps::<0b10_10_10_10>(dp),
            );
            // `−o` (the sign bit flipped, as `Neg`), permuted.
            let neg_o = _mm_permutevar_ps(_mm_xor_ps(o, _mm_set1_ps(-0.0)), perm);
            let mut sl = [0.0f32; 4];
            // SAFETY: `sl` is a writable `[f32; 4]`, exactly the 16 bytes `storeu` writes.
            unsafe { _mm_storeu_ps(sl.as_mut_ptr(), s) };
            Self {
                ray: WatertightRay {
                    origin: ray.origin,
                    kx,
                    ky,
                    kz,
                    sx: sl[0],
                    sy: sl[1],
                    sz: sl[2],
                },
                neg_o: [
                    _mm_permute_ps::<0b00_00_00_00>(neg_o),
                    _mm_permute_ps::<0b01_01_01_01>(neg_o),
                    _mm_permute_ps::<0b10_10_10_10>(neg_o),
                ],
                sx: _mm_permute_ps::<0b00_00_00_00>(s),
                sy: _mm_permute_ps::<0b01_01_01_01>(s),
                sz: _mm_permute_ps::<0b10_10_10_10>(s),
                rows: prep.rows,
            }
        }
    }

    #[cfg(test)]
    mod tests {
        use prism_math::Vec3;

        use super::*;

        /// Every field of `r` as bits (a NaN's payload included: both preparations compute
        /// each lane by the same operation on the same operands).
        fn bits(r: &Ray4) -> Vec<u32> {
            let lanes = |v: __m128| {
                let mut a = [0.0f32; 4];
                // SAFETY: `a` is a writable `[f32; 4]`, exactly the 16 bytes `storeu` writes.
                unsafe { _mm_storeu_ps(a.as_mut_ptr(), v) };
                a.map(f32::to_bits)
            };
            let w = &r.ray;
            let mut out = vec![
                w.origin.x.to_bits(),
                w.origin.y.to_bits(),
                w.origin.z.to_bits(),
                w.kx as u32,
                w.ky as u32,
                w.kz as u32,
                w.sx.to_bits(),
                w.sy.to_bits(),
                w.sz.to_bits(),
            ];
            for v in [r.neg_o[0], r.neg_o[1], r.neg_o[2], r.sx, r.sy, r.sz] {
                out.extend(lanes(v));
            }
            out.extend(r.rows.map(|o| o as u32));
            out
        }

        #[test]
        fn ray4_from_ray_is_the_two_step_preparation() {
            if !std::arch::is_x86_feature_detected!("avx2") {
                return;
            }
            let dirs = crate::test_rng::special_directions(0x5eed_0004u64, 20_000);
            let mut unit = crate::test_rng::unit_floats(0x5eed_0005u64);
            let mut f = move || unit() * 2.0 - 1.0;
            for (i, d) in dirs.into_iter().enumerate() {
                let o = match i % 3 {
                    0 => Vec3::new(0.5, -2.0, -0.0),
                    1 => Vec3::new(f() * 1e6, f(), f() * 1e-6),
                    _ => Vec3::new(f32::NAN, f32::INFINITY, f()),
                };
                // `Ray::new` would normalise; the preparation takes the direction as it is.
                let ray = Ray {
                    origin: o,
                    dir: d,
                    ..Ray::new(Vec3::ZERO, Vec3::Z)
                };
                // SAFETY: AVX2 was detected above.
                let (got, want) =
                    unsafe { (Ray4::from_ray(&ray), Ray4::new(&WatertightRay::new(&ray))) };
                assert_eq!(bits(&got), bits(&want), "ray {ray:?}");
            }
        }
    }

    /// Row `off` of vertex `VI` of `g` (see [`RowOffset`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn row<const VI: usize>(g: &Tri4, off: RowOffset) -> __m128 {
        const { assert!(VI < 3) };
        // SAFETY: `VI ≤ 2` (checked at compile time) and `off ≤ 32` (its type), so the 16
        // bytes read start at byte `48·VI + off ≤ 128` of `g`'s 144 bytes and end within
        // them; `loadu` has no alignment requirement.
        unsafe {
            _mm_loadu_ps(
                std::ptr::from_ref(g)
                    .cast::<u8>()
                    .add(48 * VI + off as usize)
                    .cast::<f32>(),
            )
        }
    }

    /// Vertex `VI` of `g` relative to the ray's origin and sheared (paper, eq. 4):
    /// `(x − sx·z, y − sy·z, z)` in the ray's permuted axes, the operations of
    /// [`crate::triangle::intersect_triangle`] in its order.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn sheared<const VI: usize>(g: &Tri4, r: &Ray4) -> (__m128, __m128, __m128) {
        let [rx, ry, rz] = r.rows;
        let x = _mm_add_ps(r.neg_o[0], row::<VI>(g, rx));
        let y = _mm_add_ps(r.neg_o[1], row::<VI>(g, ry));
        let z = _mm_add_ps(r.neg_o[2], row::<VI>(g, rz));
        (
            _mm_sub_ps(x, _mm_mul_ps(r.sx, z)),
            _mm_sub_ps(y, _mm_mul_ps(r.sy, z)),
            z,
        )
    }

    /// A magnitude beyond which an `f32` edge function keeps its sign through the scalar
    /// kernel's `f64` recomputation: `2^-98`. Proof: an edge function is `fl(fl(P) − fl(Q))`
    /// with `P`, `Q` exact products of two `f32`s (the recomputation rounds the exact `P − Q`
    /// to `f64`, then to `f32`). If `|P|, |Q| ≤ 2^-100`, it is at most `2^-99` in magnitude.
    /// Otherwise, say `|P| > 2^-100`: if `|Q| ≤ |P|/2`, `|P − Q| > 2^-101`; if not, both
    /// exceed `2^-101` and, each a product of two 24-bit significands (below `2^48`) and a
    /// power of two, are integer multiples of powers of two of at least `2^-148`, so `P − Q`
    /// is `0` or at least `2^-148` in magnitude. A nonzero `P − Q` of at least `2^-148`
    /// stays nonzero, with its sign, through both roundings (`2^-148` is an `f32`, rounding is
    /// monotonic); `P = Q` gives a zero `f32` edge function. And a nonzero `f32` edge
    /// function has the sign of `P − Q` (monotonic rounding again).
    pub(crate) const SIGN_KEPT: f32 = 1.0 / (1u128 << 98) as f32;

    /// The lanes of `g` the ray hits in `(0, t_max)`: a 4-bit mask and the same as a lane
    /// mask (all ones where hit), with each lane's `t`,
    /// `v`, `w` and `1/det` (mask 0 as soon as the edge tests reject every lane); `None` when
    /// an edge function of a lane not yet rejected is exactly zero (the caller then uses the
    /// scalar kernel). A macro, so that it is expanded inside each AVX2
    /// function (a `#[target_feature]` function cannot be forced inline).
    macro_rules! lanes {
        ($g:expr, $r:expr, $t_max:expr) => {{
            let (g, r, t_max): (&Tri4, &Ray4, f32) = ($g, $r, $t_max);
            let (ax, ay, az) = sheared::<0>(g, r);
            let (bx, by, bz) = sheared::<1>(g, r);
            let (cx, cy, cz) = sheared::<2>(g, r);
            let u = _mm_sub_ps(_mm_mul_ps(cx, by), _mm_mul_ps(cy, bx));
            let v = _mm_sub_ps(_mm_mul_ps(ax, cy), _mm_mul_ps(ay, cx));
            let w = _mm_sub_ps(_mm_mul_ps(bx, ay), _mm_mul_ps(by, ax));
            let zero = _mm_setzero_ps();
            // Rejected: a lane with one edge function below −SIGN_KEPT and one above it. The
            // scalar kernel rejects it too: with no zero edge function it tests these signs
            // as they are, and with one its `f64` recomputation keeps both signs
            // ([`SIGN_KEPT`]). `min`/`max` return one of their operands, so the two compares
            // hold for two distinct non-NaN edge functions; lanes with a NaN or with
            // magnitudes below SIGN_KEPT stay live and are decided exactly below. `live` is
            // the complement, `!(lo < −T) | !(hi > T)` (the unordered-true predicates), so
            // that "no lane live" is one `vtestps` of it. Four `min`/`max`, two compares and
            // an `or`, against the sign bits' six operations and the five of the zero test
            // this path needed before.
            let lo = _mm_min_ps(_mm_min_ps(u, v), w);
            let hi = _mm_max_ps(_mm_max_ps(u, v), w);
            let live = _mm_or_ps(
                _mm_cmpnlt_ps(lo, _mm_set1_ps(-SIGN_KEPT)),
                _mm_cmpngt_ps(hi, _mm_set1_ps(SIGN_KEPT)),
            );
            if _mm_movemask_ps(live) == 0 {
                Some((0, zero, zero, zero, zero, zero))
            } else if _mm_movemask_ps(_mm_or_ps(
                _mm_cmpeq_ps(u, zero),
                _mm_or_ps(_mm_cmpeq_ps(v, zero), _mm_cmpeq_ps(w, zero)),
            )) != 0
            {
                // A zero edge function, which the scalar kernel recomputes in f64.
                None
            } else {
                // No zero edge function: outside is exactly the scalar kernel's
                // `(u < 0 || v < 0 || w < 0) && (u > 0 || v > 0 || w > 0)` for lanes with no
                // NaN (a lane with a NaN edge function has a NaN `t` and fails the `t`
                // tests either way, as in the scalar kernel).
                let outside = _mm_and_ps(_mm_cmplt_ps(lo, zero), _mm_cmpgt_ps(hi, zero));
                let det = _mm_add_ps(_mm_add_ps(u, v), w);
                let az = _mm_mul_ps(r.sz, az);
                let bz = _mm_mul_ps(r.sz, bz);
                let cz = _mm_mul_ps(r.sz, cz);
                let t_scaled = _mm_add_ps(
                    _mm_add_ps(_mm_mul_ps(u, az), _mm_mul_ps(v, bz)),
                    _mm_mul_ps(w, cz),
                );
                // t_scaled · sign(det): flipping the sign bit is exactly the scalar multiplication
                // by ±1.
                let t_signed = _mm_xor_ps(t_scaled, _mm_and_ps(det, _mm_set1_ps(-0.0)));
                let inv_det = _mm_div_ps(_mm_set1_ps(1.0), det);
                let t = _mm_mul_ps(t_scaled, inv_det);
                let ok = _mm_andnot_ps(
                    outside,
                    _mm_and_ps(
                        _mm_and_ps(_mm_cmpneq_ps(det, zero), _mm_cmpgt_ps(t_signed, zero)),
                        _mm_and_ps(_mm_cmpgt_ps(t, zero), _mm_cmplt_ps(t, _mm_set1_ps(t_max))),
                    ),
                );
                Some((_mm_movemask_ps(ok) as u32, ok, t, v, w, inv_det))
            }
        }};
    }

    /// The body of [`closest`], a macro so that [`closest_one`] has it inline too (a
    /// `#[target_feature]` function cannot be forced inline); it returns from the function
    /// it is expanded in.
    macro_rules! closest_in_group {
        ($g:expr, $r:expr, $t_max:expr) => {{
            let (g, r, t_max): (&Tri4, &Ray4, f32) = ($g, $r, $t_max);
            let Some((mut mask, _, t, v, w, inv_det)) = lanes!(g, r, t_max) else {
                return closest_scalar(g, &r.ray, t_max);
            };
            if mask == 0 {
                return None;
            }
            let (mut ts, mut vs, mut ws, mut ids) =
                ([0.0f32; 4], [0.0f32; 4], [0.0f32; 4], [0.0f32; 4]);
            // SAFETY: each pointer is to a writable `[f32; 4]`, exactly the 16 bytes `storeu`
            // writes (no alignment requirement).
            unsafe {
                _mm_storeu_ps(ts.as_mut_ptr(), t);
                _mm_storeu_ps(vs.as_mut_ptr(), v);
                _mm_storeu_ps(ws.as_mut_ptr(), w);
                _mm_storeu_ps(ids.as_mut_ptr(), inv_det);
            }
            let mut best = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                if ts[lane] < ts[best] {
                    best = lane;
                }
                mask &= mask - 1;
            }
            Some((best, ts[best], vs[best] * ids[best], ws[best] * ids[best]))
        }};
    }

    /// Closest hit in a group, bit-identical to [`closest_scalar`].
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn closest(g: &Tri4, r: &Ray4, t_max: f32) -> Option<LaneHit> {
        closest_in_group!(g, r, t_max)
    }

    /// [`closest`] of one ray, its [`Ray4`] made here: the query of a one-group mesh
    /// ([`crate::TriangleBvh8::group_closest_hit`]) in one call (a wrapper that made the
    /// `Ray4` and called [`closest`] was two, the `Ray4` passed through memory).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn closest_one(g: &Tri4, ray: &WatertightRay, t_max: f32) -> Option<LaneHit> {
        let r = &Ray4::new(ray);
        closest_in_group!(g, r, t_max)
    }

    /// The body of [`any`] and [`any_packet`] (a macro, for the reason given at
    /// `closest_lane!`).
    macro_rules! any {
        ($g:expr, $r:expr, $t_max:expr) => {{
            let (g, r, t_max): (&Tri4, &Ray4, f32) = ($g, $r, $t_max);
            match lanes!(g, r, t_max) {
                Some((mask, ..)) => mask != 0,
                None => any_scalar(g, &r.ray, t_max),
            }
        }};
    }

    /// Any hit in a group, the same answer as [`any_scalar`].
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn any(g: &Tri4, r: &Ray4, t_max: f32) -> bool {
        any!(g, r, t_max)
    }

    /// [`any`] for the leaf loop of the any-hit packets ([`crate::packet8`]): a callee of its
    /// own, which LLVM inlines there (with [`any`]'s four callers it inlined it into none:
    /// a call of ~99 instructions per ray and group).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn any_packet(g: &Tri4, r: &Ray4, t_max: f32) -> bool {
        any!(g, r, t_max)
    }

    /// [`any`] for [`crate::kernel8::any_from_entries`], which finishes the rays of an
    /// any-hit packet alone (a callee of its own, inlined there; see [`any_packet`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn any_entries(g: &Tri4, r: &Ray4, t_max: f32) -> bool {
        any!(g, r, t_max)
    }

    /// [`any_entries`] for the FMA-form loop of [`crate::kernel8::any_from_entries_fma`]
    /// (the same operations, so the same answer).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(crate) fn any_entries_fma(g: &Tri4, r: &Ray4, t_max: f32) -> bool {
        any!(g, r, t_max)
    }

    /// The body of [`closest_lane`] and [`closest_lane_fma`] (a macro: two copies of one
    /// function body, so that each traversal loop of [`crate::kernel8`] has a callee of its
    /// own, which LLVM inlines; a `#[target_feature]` function cannot be forced inline).
    macro_rules! closest_lane {
        ($g:expr, $r:expr, $t_max:expr, $scalar:path) => {{
            let (g, r, t_max): (&Tri4, &Ray4, f32) = ($g, $r, $t_max);
            let Some((mask, ok, t, ..)) = lanes!(g, r, t_max) else {
                return $scalar(g, r, t_max);
            };
            if mask == 0 {
                return None;
            }
            // Lanes not hit become +∞; then the minimum over the four lanes in two shuffles.
            let t = _mm_blendv_ps(_mm_set1_ps(f32::INFINITY), t, ok);
            let m = _mm_min_ps(t, _mm_shuffle_ps::<0b10_11_00_01>(t, t));
            let m = _mm_min_ps(m, _mm_shuffle_ps::<0b01_00_11_10>(m, m));
            let lane = (_mm_movemask_ps(_mm_cmpeq_ps(t, m)) as u32 & mask).trailing_zeros();
            Some((lane, _mm_cvtss_f32(m)))
        }};
    }

    /// [`closest_lane_scalar`] inlined (for [`closest_lane_packet`]).
    #[inline(always)]
    fn closest_lane_scalar_inline(g: &Tri4, r: &Ray4, t_max: f32) -> Option<(u32, f32)> {
        closest_scalar(g, &r.ray, t_max).map(|h| (h.0 as u32, h.1))
    }

    /// [`closest_lane`] for the leaf loop of the closest-hit packets ([`crate::packet8`]),
    /// with the scalar fallback inline: there the cold call cost 1–2.5 % (bunny primary
    /// packets 30.0 → 29.3 Mrays/s, Sponza primary 7.77 → 7.66).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn closest_lane_packet(g: &Tri4, r: &Ray4, t_max: f32) -> Option<(u32, f32)> {
        closest_lane!(g, r, t_max, closest_lane_scalar_inline)
    }

    /// [`closest_lane`]'s answer from the scalar kernel, for the groups with an edge function
    /// exactly zero: a cold call of its own, given the whole `Ray4` (which it only reads).
    /// Measured, not derived: with it, LLVM lays out `kernel8`'s one-ray loop with 1–2.5 %
    /// fewer instructions and about 2 % more speed than with the fallback inline; the
    /// packets' leaf loop is the other way round ([`closest_lane_packet`]).
    #[cold]
    #[inline(never)]
    fn closest_lane_scalar(g: &Tri4, r: &Ray4, t_max: f32) -> Option<(u32, f32)> {
        closest_scalar(g, &r.ray, t_max).map(|h| (h.0 as u32, h.1))
    }

    /// The lane of `g` with the smallest `t` in `(0, t_max)` (the lowest such lane on a tie, as
    /// the scalar kernel), and that `t`.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn closest_lane(g: &Tri4, r: &Ray4, t_max: f32) -> Option<(u32, f32)> {
        closest_lane!(g, r, t_max, closest_lane_scalar)
    }

    /// [`closest_lane`] for the FMA-form traversal of [`crate::kernel8`]: the same operations
    /// (Rust never fuses a multiplication and an addition into an FMA), so the same bits.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(crate) fn closest_lane_fma(g: &Tri4, r: &Ray4, t_max: f32) -> Option<(u32, f32)> {
        closest_lane!(g, r, t_max, closest_lane_scalar)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_math::{Ray, Vec3};

    #[test]
    fn pack_repeats_the_last_triangle() {
        let t = |z: f32| {
            [
                Vec3::new(0.0, 0.0, z),
                Vec3::new(1.0, 0.0, z),
                Vec3::new(0.0, 1.0, z),
            ]
        };
        let g = Tri4::pack(&[t(1.0), t(2.0)]);
        assert_eq!(g.triangle(0), t(1.0));
        assert_eq!(g.triangle(1), t(2.0));
        assert_eq!(g.triangle(3), t(2.0));
        let ray = WatertightRay::new(&Ray::new(Vec3::new(0.2, 0.2, 5.0), -Vec3::Z));
        let (lane, t, ..) = closest_scalar(&g, &ray, f32::INFINITY).unwrap();
        assert!(lane == 1 && (t - 3.0).abs() < 1e-5, "{lane} {t}");
    }

    /// The SIMD kernels against the scalar one, bit for bit, on `n` cases drawn from `seed`:
    /// triangles of one to four lanes in a cube of half-size `scale`, rays from three times
    /// as far, a third aimed at a vertex and a third at an edge's midpoint (edge functions
    /// exactly zero: the scalar kernel's `f64` path), with and without a `t_max`. Returns how
    /// many groups the scalar kernel hits.
    #[cfg(target_arch = "x86_64")]
    fn compare_simd_with_scalar(seed: u64, n: usize, scale: f32) -> usize {
        let mut unit = crate::test_rng::unit_floats(seed);
        let mut f = move || unit() * 2.0 - 1.0;
        let fma = std::arch::is_x86_feature_detected!("fma");
        let mut hits = 0;
        for i in 0..n {
            let mut v = || scale * Vec3::new(f(), f(), f());
            let tris: Vec<Triangle> = (0..1 + i % 4).map(|_| [v(), v(), v()]).collect();
            let g = Tri4::pack(&tris);
            let o = 3.0 * v();
            let tri = tris[i / 3 % tris.len()];
            let target = match i % 3 {
                0 => tri[i / 9 % 3],
                1 => 0.5 * (tri[0] + tri[1]),
                _ => 0.5 * v(),
            };
            let ray = Ray::new(o, (target - o).normalize());
            let w = WatertightRay::new(&ray);
            let t_max = if i % 2 == 0 {
                f32::INFINITY
            } else {
                3.0 * scale
            };
            // SAFETY: AVX2 was detected by the caller; `closest_lane_fma` runs only where FMA
            // is detected.
            let (c, a, l, lp, lf) = unsafe {
                let r4 = sse::Ray4::new(&w);
                (
                    sse::closest(&g, &r4, t_max),
                    sse::any(&g, &r4, t_max),
                    sse::closest_lane(&g, &r4, t_max),
                    sse::closest_lane_packet(&g, &r4, t_max),
                    fma.then(|| sse::closest_lane_fma(&g, &r4, t_max)),
                )
            };
            let want = closest_scalar(&g, &w, t_max);
            let bits =
                |h: Option<LaneHit>| h.map(|h| (h.0, h.1.to_bits(), h.2.to_bits(), h.3.to_bits()));
            assert_eq!(bits(c), bits(want), "case {i} at scale {scale}");
            assert_eq!(a, want.is_some(), "case {i} at scale {scale}");
            let lane = want.map(|h| (h.0 as u32, h.1.to_bits()));
            assert_eq!(
                l.map(|(l, t)| (l, t.to_bits())),
                lane,
                "case {i} at scale {scale}"
            );
            assert_eq!(lp.map(|(l, t)| (l, t.to_bits())), lane);
            if let Some(lf) = lf {
                assert_eq!(lf.map(|(l, t)| (l, t.to_bits())), lane);
            }
            hits += usize::from(want.is_some());
        }
        hits
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn simd_kernel_is_bit_identical_to_the_scalar_kernel() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let hits = compare_simd_with_scalar(0x1234_5678u64, 20_000, 1.0);
        assert!(hits > 5_000, "{hits} hits");
    }

    /// The same at scales where the edge functions cross [`sse::SIGN_KEPT`] (`2^-98`:
    /// coordinates of about `1e-15`, whose edge functions are about `1e-30`; the lanes below
    /// it are decided by the exact test), where the scaled distance nears overflow (`3e12`)
    /// and where the edge functions overflow to `±∞` and NaN (coordinates of `1e19`–`1e20`).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn simd_kernel_is_bit_identical_at_tiny_and_huge_scales() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        for (k, scale) in [1e-15f32, 2e-15, 4e-15, 1e-14, 1e-12, 1e12, 3e12, 1e19, 1e20]
            .into_iter()
            .enumerate()
        {
            let hits = compare_simd_with_scalar(0x9876_0000u64 + k as u64, 3_000, scale);
            // Beyond ~6e12 every scaled distance overflows and nothing is hit, in either
            // kernel; below, the scales have their share of hits.
            assert!(scale > 1e13 || hits > 500, "{hits} hits at scale {scale}");
        }
    }

    /// [`sse::SIGN_KEPT`]'s claim, on the edge function `cx·by − cy·bx` as the scalar kernel
    /// computes it in `f32` and recomputes it in `f64`: beyond the bound both have the same
    /// nonzero sign, on 200 000 near-cancelling products (factors one to three ulps apart, at
    /// exponents where the products fall from `2^-60` to below `2^-150`); and the bound is
    /// needed: an edge function of `2^-149` in `f32` (the products `(4t + 3)·2^-150` and
    /// `(4t + 2)·2^-150`, the first a rounding tie) recomputes to `0`.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn edge_functions_beyond_sign_kept_keep_their_sign_in_f64() {
        let edge = |cx: f32, by: f32, cy: f32, bx: f32| {
            let f32_edge = cx * by - cy * bx;
            let (cx, by, cy, bx) = (cx as f64, by as f64, cy as f64, bx as f64);
            (f32_edge, (cx * by - cy * bx) as f32)
        };
        // t = 3·2^21: 4t + 2 = 2·12 582 913 and 4t + 3 = 3·8 388 609, factors below 2^24.
        let p2 = |e: i32| 2f32.powi(e);
        let (e, r) = edge(
            3.0 * p2(-75),
            8_388_609.0 * p2(-75),
            2.0 * p2(-75),
            12_582_913.0 * p2(-75),
        );
        assert_eq!((e.to_bits(), r.to_bits()), (p2(-149).to_bits(), 0));
        assert!(e < sse::SIGN_KEPT);

        let mut unit = crate::test_rng::unit_floats(0x0b0b_0b0bu64);
        let mut near = |x: f32| {
            let k = (unit() * 7.0) as i32 - 3;
            f32::from_bits((x.to_bits() as i32 + k) as u32)
        };
        let mut unit = crate::test_rng::unit_floats(0x7777_1234u64);
        let (mut beyond, mut within) = (0, 0);
        for _ in 0..200_000 {
            let ea = -30 - (unit() * 46.0) as i32;
            let eb = -30 - (unit() * 46.0) as i32;
            let sign = if unit() < 0.5 { -1.0 } else { 1.0 };
            let cx = (1.0 + unit()) * p2(ea);
            let by = sign * (1.0 + unit()) * p2(eb);
            let (cy, bx) = (near(cx), near(by));
            let (e, r) = edge(cx, by, cy, bx);
            if e.abs() > sse::SIGN_KEPT {
                beyond += 1;
                assert!(
                    r != 0.0 && (r < 0.0) == (e < 0.0),
                    "{cx:e} {by:e} {cy:e} {bx:e}"
                );
            } else if e != 0.0 {
                within += 1;
            }
        }
        assert!(
            beyond > 10_000 && within > 10_000,
            "{beyond} beyond, {within} within"
        );
    }
}
