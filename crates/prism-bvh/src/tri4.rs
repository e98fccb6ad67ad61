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
    use crate::triangle::WatertightRay;

    /// The ray of the watertight test broadcast to four lanes.
    #[derive(Clone, Copy)]
    pub(crate) struct Ray4 {
        pub ray: WatertightRay,
        o: [__m128; 3],
        sx: __m128,
        sy: __m128,
        sz: __m128,
    }

    impl Ray4 {
        /// The ray broadcast.
        #[inline]
        #[target_feature(enable = "avx2")]
        pub fn new(ray: &WatertightRay) -> Self {
            let o = ray.origin.to_array();
            Self {
                ray: *ray,
                o: [
                    _mm_set1_ps(o[ray.kx]),
                    _mm_set1_ps(o[ray.ky]),
                    _mm_set1_ps(o[ray.kz]),
                ],
                sx: _mm_set1_ps(ray.sx),
                sy: _mm_set1_ps(ray.sy),
                sz: _mm_set1_ps(ray.sz),
            }
        }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    fn load(row: &[f32; 4]) -> __m128 {
        // SAFETY: `row` is a valid, readable `[f32; 4]`: exactly the 16 bytes `loadu` reads
        // (it has no alignment requirement).
        unsafe { _mm_loadu_ps(row.as_ptr()) }
    }

    /// The lanes of `g` the ray hits in `(0, t_max)`: a 4-bit mask and the same as a lane
    /// mask (all ones where hit), with each lane's `t`,
    /// `v`, `w` and `1/det` (mask 0 as soon as the edge tests reject every lane); `None` when
    /// an edge function of a lane not yet rejected is exactly zero (the caller then uses the
    /// scalar kernel). A macro, so that it is expanded inside each AVX2
    /// function (a `#[target_feature]` function cannot be forced inline).
    macro_rules! lanes {
        ($g:expr, $r:expr, $t_max:expr) => {{
            let (g, r, t_max): (&Tri4, &Ray4, f32) = ($g, $r, $t_max);
            // `min(2)` changes no axis (all are < 3) but proves the row indices below are < 9,
            // so the nine row reads need no bounds checks.
            let (kx, ky, kz) = (r.ray.kx.min(2), r.ray.ky.min(2), r.ray.kz.min(2));
            let vert = |vi: usize| {
                let x = _mm_sub_ps(load(&g.v[3 * vi + kx]), r.o[0]);
                let y = _mm_sub_ps(load(&g.v[3 * vi + ky]), r.o[1]);
                let z = _mm_sub_ps(load(&g.v[3 * vi + kz]), r.o[2]);
                (
                    _mm_sub_ps(x, _mm_mul_ps(r.sx, z)),
                    _mm_sub_ps(y, _mm_mul_ps(r.sy, z)),
                    z,
                )
            };
            let (ax, ay, az) = vert(0);
            let (bx, by, bz) = vert(1);
            let (cx, cy, cz) = vert(2);
            let u = _mm_sub_ps(_mm_mul_ps(cx, by), _mm_mul_ps(cy, bx));
            let v = _mm_sub_ps(_mm_mul_ps(ax, cy), _mm_mul_ps(ay, cx));
            let w = _mm_sub_ps(_mm_mul_ps(bx, ay), _mm_mul_ps(by, ax));
            let zero = _mm_setzero_ps();
            let any_zero = _mm_or_ps(
                _mm_cmpeq_ps(u, zero),
                _mm_or_ps(_mm_cmpeq_ps(v, zero), _mm_cmpeq_ps(w, zero)),
            );
            // Outside: the edge functions have mixed signs. In the sign bits, `u | v | w` says
            // "some is negative" and `u & v & w` "all are", so `or & !and` is "mixed", which
            // for lanes with no zero and no NaN edge function is exactly the scalar kernel's
            // `(u < 0 || v < 0 || w < 0) && (u > 0 || v > 0 || w > 0)` (5 operations instead
            // of 9 compares and 5 ors). Lanes with a zero stay in play below whatever their
            // sign bits say; a NaN edge function (an overflow) may now count as outside where
            // the compares said inside, but such a lane fails the `t` tests either way, so no
            // answer changes. The arithmetic shift spreads the sign over the lane.
            let or = _mm_or_ps(u, _mm_or_ps(v, w));
            let and = _mm_and_ps(u, _mm_and_ps(v, w));
            let outside = _mm_castsi128_ps(_mm_srai_epi32::<31>(_mm_castps_si128(_mm_andnot_ps(
                and, or,
            ))));
            // Lanes still in play: inside all edges, or with a zero edge function (which the
            // scalar kernel would recompute in f64, so its f32 signs decide nothing).
            let zero_lanes = _mm_movemask_ps(any_zero);
            let live = (!_mm_movemask_ps(outside) | zero_lanes) & 0xF;
            if live == 0 {
                Some((0, zero, zero, zero, zero, zero))
            } else if zero_lanes != 0 {
                None
            } else {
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
        ($g:expr, $r:expr, $t_max:expr) => {{
            let (g, r, t_max): (&Tri4, &Ray4, f32) = ($g, $r, $t_max);
            let Some((mask, ok, t, ..)) = lanes!(g, r, t_max) else {
                return closest_scalar(g, &r.ray, t_max).map(|h| (h.0 as u32, h.1));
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

    /// The lane of `g` with the smallest `t` in `(0, t_max)` (the lowest such lane on a tie, as
    /// the scalar kernel), and that `t`.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn closest_lane(g: &Tri4, r: &Ray4, t_max: f32) -> Option<(u32, f32)> {
        closest_lane!(g, r, t_max)
    }

    /// [`closest_lane`] for the FMA-form traversal of [`crate::kernel8`]: the same operations
    /// (Rust never fuses a multiplication and an addition into an FMA), so the same bits.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(crate) fn closest_lane_fma(g: &Tri4, r: &Ray4, t_max: f32) -> Option<(u32, f32)> {
        closest_lane!(g, r, t_max)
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

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn simd_kernel_is_bit_identical_to_the_scalar_kernel() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut unit = crate::test_rng::unit_floats(0x1234_5678u64);
        let mut f = move || unit() * 2.0 - 1.0;
        for i in 0..20_000 {
            let mut v = || Vec3::new(f(), f(), f());
            let tris: Vec<Triangle> = (0..1 + i % 4).map(|_| [v(), v(), v()]).collect();
            let g = Tri4::pack(&tris);
            let o = 3.0 * Vec3::new(f(), f(), f());
            let ray = Ray::new(o, (Vec3::new(f(), f(), f()) * 0.5 - o).normalize());
            let w = WatertightRay::new(&ray);
            let t_max = if i % 2 == 0 { f32::INFINITY } else { 3.0 };
            // SAFETY: AVX2 was detected above.
            let (c, a) = unsafe {
                let r4 = sse::Ray4::new(&w);
                (sse::closest(&g, &r4, t_max), sse::any(&g, &r4, t_max))
            };
            let want = closest_scalar(&g, &w, t_max);
            assert_eq!(
                c.map(|h| (h.0, h.1.to_bits(), h.2.to_bits(), h.3.to_bits())),
                want.map(|h| (h.0, h.1.to_bits(), h.2.to_bits(), h.3.to_bits()))
            );
            assert_eq!(a, want.is_some());
        }
    }
}
