//! One triangle against eight rays per AVX2 step: the watertight test of [`crate::tri4`] with
//! the rays in the lanes instead of the triangles, for the leaves of coherent packets
//! ([`crate::packet8`]).
//!
//! The group kernel ([`crate::tri4::sse`]) tests four triangles against one ray per step;
//! where many rays of a packet enter one leaf (camera rays, shadow rays toward one light),
//! testing each triangle against eight rays per step does the same work with half as many
//! instructions, in vectors twice as wide. Each lane evaluates exactly the operations the
//! group kernel evaluates for that ray and triangle, in the same order, and IEEE operations
//! act lane by lane, so which operand sits in which lane changes no bit: each ray gets
//! [`intersect_triangle`]'s `t`. Every lane must read the same vertex rows, so the rays must
//! share one axis permutation `(kx, ky, kz)` of the watertight test: the rays of a coherent
//! packet nearly always do, and a packet whose rays do not keeps the per-ray leaves
//! ([`Rays16::new`] returns `None`). Where a ray's edge function with a triangle is exactly
//! zero and the sign test has not rejected it, that ray and triangle go to the scalar kernel
//! (its `f64` recomputation), as the group kernel hands it the whole group.
//!
//! A triangle is taken as hit by a ray only at `t < t_max` of that ray, triangles in the order
//! of the groups and of their lanes, so the first triangle reaching the smallest `t` wins, as
//! in the one-ray leaf loop (which keeps the lowest lane of a group on a tie, and a later group
//! only when strictly nearer). A group's spare lanes repeat its last triangle and never win.

use std::arch::x86_64::*;

use prism_math::Ray;

use crate::tri4::Tri4;
use crate::tri4::sse::SIGN_KEPT;
use crate::triangle::{AXES, WatertightRay, intersect_triangle};
use crate::triangle_bvh8::PACKET;

/// The 16 rays of a packet prepared for the ray-parallel test: their common axis
/// permutation, their permuted and negated origins and their shears, eight rays a vector.
pub(crate) struct Rays16 {
    /// The axes `kx`, `ky`, `kz` shared by the rays.
    axes: [usize; 3],
    /// `−o[kx]`, `−o[ky]`, `−o[kz]` of the rays, in two halves of eight.
    neg_o: [[__m256; 2]; 3],
    /// `sx`, `sy`, `sz` of the rays, in two halves.
    shear: [[__m256; 2]; 3],
}

/// A packet's [`Rays16`], made at the first leaf that many of its rays enter (a packet whose
/// leaves few rays enter each, as on a finely tessellated mesh, never pays for it). On the
/// stack of the packet query, so the large variant is not boxed.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Lanes {
    /// Not made yet.
    Unmade,
    /// The rays do not share one axis permutation.
    Refused,
    /// Made.
    Made(Rays16),
}

impl Lanes {
    /// The packet's [`Rays16`] (of its origins `o` and directions `d`, see [`Rays16::new`]),
    /// made now if not yet; `None` if its rays do not share one axis permutation.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn get(&mut self, o: &[[__m256; 2]; 3], d: &[[__m256; 2]; 3]) -> Option<&Rays16> {
        if let Lanes::Unmade = self {
            *self = match Rays16::new(o, d) {
                Some(r) => Lanes::Made(r),
                None => Lanes::Refused,
            };
        }
        match self {
            Lanes::Made(r) => Some(r),
            _ => None,
        }
    }
}

#[cfg(test)]
thread_local! {
    /// Test-only count of the leaves tested in the lanes (a half of eight or all 16 rays), so
    /// that the packet tests can show they took this path.
    pub(crate) static LEAVES_IN_LANES: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Counts a leaf tested in the lanes (tests only).
#[inline(always)]
fn count_leaf() {
    #[cfg(test)]
    LEAVES_IN_LANES.with(|c| c.set(c.get() + 1));
}

/// The lane mask (all ones or zero per `f32` lane) of the low eight bits of `bits`.
#[inline]
#[target_feature(enable = "avx2")]
fn lane_mask(bits: u32) -> __m256 {
    let lanes = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    let set = _mm256_and_si256(_mm256_set1_epi32(bits as i32), lanes);
    _mm256_castsi256_ps(_mm256_cmpeq_epi32(set, lanes))
}

/// The rays of half `h` in `live_rays` (a lane mask) that hit triangle `lane` of `g` at
/// `0 < t < t_max` (a lane mask), with their `t` (see the module docs). Lanes outside
/// `live_rays` must have `t_max = −∞`. A macro, so that it is expanded inside each AVX2
/// function (a `#[target_feature]` function cannot be forced inline, and LLVM called it:
/// 16 % of the Sponza camera packets' time in calls).
macro_rules! hits {
    ($rays:expr, $all:expr, $g:expr, $lane:expr, $h:expr, $live_rays:expr, $t_max:expr) => {{
        let (rays, g, lane, h): (&Rays16, &Tri4, usize, usize) = ($rays, $g, $lane, $h);
        let (live_rays, t_max): (__m256, __m256) = ($live_rays, $t_max);
        let [kx, ky, kz] = rays.axes;
        let (no, s) = (&rays.neg_o, &rays.shear);
        // Vertex `vi` relative to the origins and sheared, as `tri4::sse::sheared`.
        let sheared = |vi: usize| {
            let b = |k: usize| _mm256_broadcast_ss(&g.v[3 * vi + k][lane]);
            let x = _mm256_add_ps(no[0][h], b(kx));
            let y = _mm256_add_ps(no[1][h], b(ky));
            let z = _mm256_add_ps(no[2][h], b(kz));
            (
                _mm256_sub_ps(x, _mm256_mul_ps(s[0][h], z)),
                _mm256_sub_ps(y, _mm256_mul_ps(s[1][h], z)),
                z,
            )
        };
        let (ax, ay, az) = sheared(0);
        let (bx, by, bz) = sheared(1);
        let (cx, cy, cz) = sheared(2);
        let u = _mm256_sub_ps(_mm256_mul_ps(cx, by), _mm256_mul_ps(cy, bx));
        let v = _mm256_sub_ps(_mm256_mul_ps(ax, cy), _mm256_mul_ps(ay, cx));
        let w = _mm256_sub_ps(_mm256_mul_ps(bx, ay), _mm256_mul_ps(by, ax));
        let zero = _mm256_setzero_ps();
        // The group kernel's sign test (`tri4::sse::lanes!`, which proves it): live are
        // the lanes not rejected for certain.
        let lo = _mm256_min_ps(_mm256_min_ps(u, v), w);
        let hi = _mm256_max_ps(_mm256_max_ps(u, v), w);
        let live = _mm256_and_ps(
            live_rays,
            _mm256_or_ps(
                _mm256_cmp_ps::<_CMP_NLT_UQ>(lo, _mm256_set1_ps(-SIGN_KEPT)),
                _mm256_cmp_ps::<_CMP_NGT_UQ>(hi, _mm256_set1_ps(SIGN_KEPT)),
            ),
        );
        if _mm256_testz_ps(live, live) != 0 {
            (zero, zero, zero, zero)
        } else {
            let has_zero = _mm256_or_ps(
                _mm256_cmp_ps::<_CMP_EQ_OQ>(u, zero),
                _mm256_or_ps(
                    _mm256_cmp_ps::<_CMP_EQ_OQ>(v, zero),
                    _mm256_cmp_ps::<_CMP_EQ_OQ>(w, zero),
                ),
            );
            let outside = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_LT_OQ>(lo, zero),
                _mm256_cmp_ps::<_CMP_GT_OQ>(hi, zero),
            );
            let det = _mm256_add_ps(_mm256_add_ps(u, v), w);
            let az = _mm256_mul_ps(s[2][h], az);
            let bz = _mm256_mul_ps(s[2][h], bz);
            let cz = _mm256_mul_ps(s[2][h], cz);
            let t_scaled = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(u, az), _mm256_mul_ps(v, bz)),
                _mm256_mul_ps(w, cz),
            );
            let t_signed = _mm256_xor_ps(t_scaled, _mm256_and_ps(det, _mm256_set1_ps(-0.0)));
            let inv_det = _mm256_div_ps(_mm256_set1_ps(1.0), det);
            let t = _mm256_mul_ps(t_scaled, inv_det);
            // `intersect_triangle`'s barycentrics, the same products.
            let (b1, b2) = (_mm256_mul_ps(v, inv_det), _mm256_mul_ps(w, inv_det));
            let ok = _mm256_andnot_ps(
                outside,
                _mm256_and_ps(
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_NEQ_UQ>(det, zero),
                        _mm256_cmp_ps::<_CMP_GT_OQ>(t_signed, zero),
                    ),
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_GT_OQ>(t, zero),
                        _mm256_cmp_ps::<_CMP_LT_OQ>(t, t_max),
                    ),
                ),
            );
            let scalar = _mm256_and_ps(live, has_zero);
            if _mm256_testz_ps(scalar, scalar) == 0 {
                rays.scalar_hits($all, g, lane, h, live, scalar, [ok, t, b1, b2], t_max)
            } else {
                (_mm256_and_ps(ok, live), t, b1, b2)
            }
        }
    }};
}

impl Rays16 {
    /// The rays prepared, from their origins `o` and directions `d` by axis in two halves
    /// (every lane a ray to trace: a packet's other lanes hold copies of a traced ray), when
    /// they share one axis permutation. Bit for bit [`WatertightRay::new`] of each ray: the
    /// case of its table from the same compares, the same divisions lane by lane.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn new(o: &[[__m256; 2]; 3], d: &[[__m256; 2]; 3]) -> Option<Self> {
        let sign = _mm256_set1_ps(-0.0);
        let bits = |m: [__m256; 2]| {
            _mm256_movemask_ps(m[0]) as u32 | (_mm256_movemask_ps(m[1]) as u32) << 8
        };
        let abs = d.map(|dk| dk.map(|v| _mm256_andnot_ps(sign, v)));
        let gt = |a: usize, b: usize| {
            bits([0, 1].map(|h| _mm256_cmp_ps::<_CMP_GT_OQ>(abs[a][h], abs[b][h])))
        };
        let negative =
            d.map(|dk| bits(dk.map(|v| _mm256_cmp_ps::<_CMP_LT_OQ>(v, _mm256_setzero_ps()))));
        // `WatertightRay::new`'s case, a bit per ray: `|d|.xxy > |d|.yzz`, then `d < 0`.
        let (xy, xz, yz) = (gt(0, 1), gt(0, 2), gt(1, 2));
        // The rays' `kz` as `AXES` picks it (x where `xy && xz`, y where `!xy && yz`, z
        // otherwise): they share `(kx, ky, kz)` exactly when they share `kz` and the sign of
        // `d[kz]`, which alone decides whether `kx` and `ky` swap.
        let all = (1u32 << PACKET) - 1;
        let (on_x, on_y) = (xy & xz, !xy & yz & all);
        let kz = [on_x, on_y, !(on_x | on_y) & all]
            .iter()
            .position(|&m| m == all)?;
        if negative[kz] != 0 && negative[kz] != all {
            return None;
        }
        // Ray 0's case, whose axes are then every ray's.
        let case = [xy, xz, yz, negative[0], negative[1], negative[2]]
            .iter()
            .enumerate()
            .fold(0, |c, (b, &m)| c | (m as usize & 1) << b);
        let axes = AXES[case];
        debug_assert_eq!(axes[2] as usize, kz);
        let [kx, ky, kz] = axes.map(|a| a as usize);
        let one = _mm256_set1_ps(1.0);
        Some(Self {
            axes: [kx, ky, kz],
            // As `Ray4::new`: the sign flipped, then the coordinates permuted.
            neg_o: [kx, ky, kz].map(|k| o[k].map(|v| _mm256_xor_ps(v, sign))),
            shear: [d[kx], d[ky], [one; 2]].map(|n| [0, 1].map(|h| _mm256_div_ps(n[h], d[kz][h]))),
        })
    }

    /// [`hits!`] with the lanes of `scalar` decided by the scalar kernel.
    #[cold]
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    fn scalar_hits(
        &self,
        rays: &[Ray; PACKET],
        g: &Tri4,
        lane: usize,
        h: usize,
        live: __m256,
        scalar: __m256,
        simd: [__m256; 4],
        t_max: __m256,
    ) -> (__m256, __m256, __m256, __m256) {
        let mut out = [[0.0f32; 8]; 4];
        let mut tms = [0.0f32; 8];
        // SAFETY: each pointer is to a writable `[f32; 8]`, exactly the 32 bytes `storeu`
        // writes.
        unsafe {
            for (o, v) in out.iter_mut().zip(simd) {
                _mm256_storeu_ps(o.as_mut_ptr(), v);
            }
            _mm256_storeu_ps(tms.as_mut_ptr(), t_max);
        }
        let [v0, v1, v2] = g.triangle(lane);
        let mut left = _mm256_movemask_ps(scalar) as u32;
        while left != 0 {
            let l = left.trailing_zeros() as usize;
            left &= left - 1;
            let ray = WatertightRay::new(&rays[8 * h + l]);
            let hit = intersect_triangle(&ray, tms[l], v0, v1, v2);
            out[0][l] = f32::from_bits(if hit.is_some() { u32::MAX } else { 0 });
            if let Some(hit) = hit {
                (out[1][l], out[2][l], out[3][l]) = (hit.t, hit.b1, hit.b2);
            }
        }
        // SAFETY: each pointer is to a readable `[f32; 8]`, the 32 bytes `loadu` reads.
        let [ok, t, b1, b2] = out.map(|o| unsafe { _mm256_loadu_ps(o.as_ptr()) });
        (_mm256_and_ps(ok, live), t, b1, b2)
    }

    /// The closest hits of the rays in `active` (bit `i` for ray `i`: `rays[i]`, the ray the
    /// lanes were made of) with the triangles of `groups` (numbered from `first`), nearer
    /// than `t_max`: each ray hit nearer gets its `t` in `t_max`, `4·group + lane` in `found`
    /// and the barycentrics `b1`, `b2` of [`intersect_triangle`] in `bary[0]`, `bary[1]`.
    /// Returns the rays hit nearer.
    #[inline]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    pub fn closest(
        &self,
        rays: &[Ray; PACKET],
        groups: &[Tri4],
        first: u32,
        active: u32,
        t_max: &mut [f32; PACKET],
        found: &mut [i32; PACKET],
        bary: &mut [[f32; PACKET]; 2],
    ) -> u32 {
        let mut improved = 0;
        for h in 0..2 {
            let bits = active >> (8 * h) & 0xFF;
            if bits == 0 {
                continue;
            }
            count_leaf();
            let live = lane_mask(bits);
            // SAFETY: `t_max[8h..8h + 8]` and `found[8h..8h + 8]` are in bounds (h < 2): the
            // 32 bytes each `loadu` reads.
            let (tm_in, mut id) = unsafe {
                (
                    _mm256_loadu_ps(t_max[8 * h..].as_ptr()),
                    _mm256_castsi256_ps(_mm256_loadu_si256(found[8 * h..].as_ptr().cast())),
                )
            };
            let mut tm = _mm256_blendv_ps(_mm256_set1_ps(f32::NEG_INFINITY), tm_in, live);
            let mut hit = _mm256_setzero_ps();
            let (mut b1, mut b2) = (hit, hit);
            for (gi, g) in (first..).zip(groups) {
                for lane in 0..4 {
                    let (ok, t, v, w) = hits!(self, rays, g, lane, h, live, tm);
                    tm = _mm256_blendv_ps(tm, t, ok);
                    b1 = _mm256_blendv_ps(b1, v, ok);
                    b2 = _mm256_blendv_ps(b2, w, ok);
                    let tag = _mm256_castsi256_ps(_mm256_set1_epi32((4 * gi + lane as u32) as i32));
                    id = _mm256_blendv_ps(id, tag, ok);
                    hit = _mm256_or_ps(hit, ok);
                }
            }
            let hit_bits = _mm256_movemask_ps(hit) as u32;
            if hit_bits != 0 {
                improved |= hit_bits << (8 * h);
                // SAFETY: as for the loads above, the 32 bytes each `storeu` writes.
                unsafe {
                    for (b, v) in bary.iter_mut().zip([b1, b2]) {
                        let old = _mm256_loadu_ps(b[8 * h..].as_ptr());
                        _mm256_storeu_ps(b[8 * h..].as_mut_ptr(), _mm256_blendv_ps(old, v, hit));
                    }
                    _mm256_storeu_ps(
                        t_max[8 * h..].as_mut_ptr(),
                        _mm256_blendv_ps(tm_in, tm, live),
                    );
                    _mm256_storeu_si256(
                        found[8 * h..].as_mut_ptr().cast(),
                        _mm256_castps_si256(id),
                    );
                }
            }
        }
        improved
    }

    /// The rays of `active` (bit `i` for ray `i`) that hit a triangle of `groups` nearer
    /// than their `t_max`.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn any(
        &self,
        rays: &[Ray; PACKET],
        groups: &[Tri4],
        active: u32,
        t_max: &[f32; PACKET],
    ) -> u32 {
        let mut occluded = 0;
        for h in 0..2 {
            let bits = active >> (8 * h) & 0xFF;
            if bits == 0 {
                continue;
            }
            count_leaf();
            let mut live = lane_mask(bits);
            // SAFETY: `t_max[8h..8h + 8]` is in bounds (h < 2): the 32 bytes `loadu` reads.
            let tm_in = unsafe { _mm256_loadu_ps(t_max[8 * h..].as_ptr()) };
            let mut tm = _mm256_blendv_ps(_mm256_set1_ps(f32::NEG_INFINITY), tm_in, live);
            'groups: for g in groups {
                for lane in 0..4 {
                    let (ok, ..) = hits!(self, rays, g, lane, h, live, tm);
                    if _mm256_testz_ps(ok, ok) == 0 {
                        // Occluded rays are done.
                        live = _mm256_andnot_ps(ok, live);
                        tm = _mm256_blendv_ps(tm, _mm256_set1_ps(f32::NEG_INFINITY), ok);
                        if _mm256_testz_ps(live, live) != 0 {
                            break 'groups;
                        }
                    }
                }
            }
            occluded |= (bits & !(_mm256_movemask_ps(live) as u32)) << (8 * h);
        }
        occluded
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::unit_floats;
    use prism_math::Vec3;

    /// Whether an `f32` edge function of the ray with the triangle is exactly zero (the
    /// kernels' operations, before the scalar kernel's `f64` recomputation).
    fn zero_edge(r: &WatertightRay, tri: &[Vec3; 3]) -> bool {
        let (kx, ky, kz) = (r.kx as usize, r.ky as usize, r.kz as usize);
        let p = tri.map(|v| (v - r.origin).to_array());
        let s = p.map(|a| (a[kx] - r.sx * a[kz], a[ky] - r.sy * a[kz]));
        let [(ax, ay), (bx, by), (cx, cy)] = s;
        [cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax].contains(&0.0)
    }

    /// The origins and directions of `rays` by axis, in halves of eight.
    #[target_feature(enable = "avx2")]
    fn by_axis(rays: &[Ray; PACKET]) -> ([[__m256; 2]; 3], [[__m256; 2]; 3]) {
        let v = |f: &dyn Fn(&Ray) -> Vec3, k: usize| {
            let a: [f32; PACKET] = std::array::from_fn(|i| f(&rays[i])[k]);
            // SAFETY: `a[0..8]`, `a[8..16]` are readable: the 32 bytes each `loadu` reads.
            unsafe {
                [
                    _mm256_loadu_ps(a.as_ptr()),
                    _mm256_loadu_ps(a[8..].as_ptr()),
                ]
            }
        };
        (
            [0, 1, 2].map(|k| v(&|r| r.origin, k)),
            [0, 1, 2].map(|k| v(&|r| r.dir, k)),
        )
    }

    /// Rays of one permutation through random triangles, many aimed at their vertices and
    /// edges (edge functions exactly zero: the scalar fallback) and some at integer grids
    /// (exact ties): each ray's closest hit (`t`, triangle, barycentrics) and occlusion are
    /// those of the scalar kernel over the triangles in order, bit for bit; a ray not active
    /// is left as it was.
    #[test]
    fn eight_rays_a_step_are_the_scalar_kernel() {
        if !is_x86_feature_detected!("avx2") {
            return;
        }
        let mut f = unit_floats(7);
        let (mut fallbacks, mut hits) = (0, 0);
        for case in 0..400 {
            let grid = case % 4 == 0;
            let mut p = || {
                let v = Vec3::new(f() * 4.0 - 2.0, f() * 4.0 - 2.0, f() * 2.0 + 3.0);
                if grid { v.round() } else { v }
            };
            let tris: Vec<[Vec3; 3]> = (0..8).map(|_| [p(), p(), p()]).collect();
            let groups: Vec<Tri4> = tris.chunks(4).map(Tri4::pack).collect();
            let origin = Vec3::new(0.0, 0.0, -1.0 - (case % 3) as f32);
            let rays: [Ray; PACKET] = std::array::from_fn(|i| {
                let target = match i % 4 {
                    // A vertex, an edge's midpoint, a point inside, a point anywhere.
                    0 => tris[i % 8][i % 3],
                    1 => (tris[i % 8][0] + tris[i % 8][1]) * 0.5,
                    2 => (tris[i % 8][0] + tris[i % 8][1] + tris[i % 8][2]) / 3.0,
                    _ => Vec3::new(f() - 0.5, f() - 0.5, 4.0),
                };
                let mut r = Ray::new(origin, target - origin);
                r.t_max = if i == 5 { 1.2 } else { f32::INFINITY };
                r
            });
            // SAFETY: AVX2 was detected above.
            let lanes = unsafe {
                let (o, d) = by_axis(&rays);
                Rays16::new(&o, &d).expect("one permutation: all directions near +z")
            };
            let active = 0xFFFF & !(1 << 9);
            let mut t_max: [f32; PACKET] = std::array::from_fn(|i| rays[i].t_max);
            let mut found = [-1i32; PACKET];
            let mut bary = [[0.0f32; PACKET]; 2];
            // SAFETY: AVX2 was detected above.
            let (occluded, improved) = unsafe {
                (
                    lanes.any(&rays, &groups, active, &t_max),
                    lanes.closest(&rays, &groups, 0, active, &mut t_max, &mut found, &mut bary),
                )
            };
            for (i, ray) in rays.iter().enumerate() {
                let wt = WatertightRay::new(ray);
                let mut best = None;
                let mut tm = ray.t_max;
                for (k, tri) in tris.iter().enumerate() {
                    if let Some(h) = intersect_triangle(&wt, tm, tri[0], tri[1], tri[2]) {
                        tm = h.t;
                        best = Some((k as i32, h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits()));
                    }
                    fallbacks += usize::from(zero_edge(&wt, tri));
                }
                if i == 9 {
                    assert_eq!((found[i], t_max[i].to_bits()), (-1, ray.t_max.to_bits()));
                    assert_eq!((occluded >> i & 1, improved >> i & 1), (0, 0));
                    continue;
                }
                let got = (found[i] >= 0).then(|| {
                    let (t, b1, b2) = (t_max[i], bary[0][i], bary[1][i]);
                    (found[i], t.to_bits(), b1.to_bits(), b2.to_bits())
                });
                assert_eq!(got, best, "case {case} ray {i}");
                assert_eq!(
                    occluded >> i & 1 == 1,
                    best.is_some(),
                    "case {case} ray {i}"
                );
                assert_eq!(
                    improved >> i & 1 == 1,
                    best.is_some(),
                    "case {case} ray {i}"
                );
                hits += usize::from(best.is_some());
            }
        }
        assert!(fallbacks > 100, "only {fallbacks} zero edge functions");
        assert!(hits > 2000, "only {hits} hits");
    }

    /// Rays of two permutations are not one set of lanes; rays of one are, whatever case of
    /// `AXES` each falls in.
    #[test]
    fn mixed_permutations_are_refused() {
        if !is_x86_feature_detected!("avx2") {
            return;
        }
        let mut rays = [Ray::new(Vec3::ZERO, Vec3::new(0.1, 0.2, 1.0)); PACKET];
        // SAFETY: AVX2 was detected above.
        unsafe {
            let (o, d) = by_axis(&rays);
            assert!(Rays16::new(&o, &d).is_some());
            rays[11] = Ray::new(Vec3::ZERO, Vec3::new(1.0, 0.2, 0.1));
            let (o, d) = by_axis(&rays);
            assert!(Rays16::new(&o, &d).is_none());
            // The same dominant axis with the other sign swaps kx and ky.
            rays[11] = Ray::new(Vec3::ZERO, Vec3::new(0.1, 0.2, -1.0));
            let (o, d) = by_axis(&rays);
            assert!(Rays16::new(&o, &d).is_none());
            // Another order of the two minor axes (another case of the table), the same axes.
            rays[11] = Ray::new(Vec3::ZERO, Vec3::new(0.2, 0.1, 1.0));
            let (o, d) = by_axis(&rays);
            assert!(Rays16::new(&o, &d).is_some());
        }
        // Random packets near the table's boundaries (components of nearly equal magnitude,
        // signs flipped, zeros): refused exactly when the rays' `WatertightRay`s differ in
        // axes, and the shared axes are theirs.
        let mut f = unit_floats(5);
        let mut made = [0; 2];
        for _ in 0..3000 {
            let base = [f() - 0.5, f() - 0.5, f() - 0.5];
            let rays: [Ray; PACKET] = std::array::from_fn(|_| {
                let mut c = |k: usize| match (f() * 96.0) as u32 {
                    0 => -base[k],
                    1 => 0.0,
                    _ => base[k] + (f() - 0.5) * 0.05,
                };
                let d = Vec3::new(c(0), c(1), c(2));
                Ray::new(Vec3::ZERO, if d == Vec3::ZERO { Vec3::Z } else { d })
            });
            let axes = rays.map(|r| {
                let w = WatertightRay::new(&r);
                [w.kx as usize, w.ky as usize, w.kz as usize]
            });
            // SAFETY: AVX2 was detected above.
            let lanes = unsafe {
                let (o, d) = by_axis(&rays);
                Rays16::new(&o, &d)
            };
            let shared = axes.iter().all(|a| *a == axes[0]);
            assert_eq!(lanes.as_ref().map(|l| l.axes), shared.then_some(axes[0]));
            made[usize::from(shared)] += 1;
        }
        assert!(made[0] > 300 && made[1] > 300, "{made:?}");
    }
}
