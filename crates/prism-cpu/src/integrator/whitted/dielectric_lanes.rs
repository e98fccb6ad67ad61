//! The split of a ray at a smooth dielectric, four hits at a time in SIMD lanes ([`F32x4`]):
//! per lane, operation for operation, what the wavefront's scalar dielectric case computes —
//! the side (`entering`), the normal and `η` on the incident side, `cosθi`, the Fresnel
//! reflectance ([`fresnel_dielectric`]), the mirror direction ([`reflect`]), the Snell
//! direction ([`refract`], none under total internal reflection) and each child's offset
//! origin ([`spawn`]'s normal choice, then [`offset_ray_origin`] per axis) — so the same bits.
//! Only hits whose point carries no transform error (`SurfaceHit::p_exact`) come here, where
//! `SurfaceHit::origin` is the offset alone. Tested against the scalar functions.
//!
//! [`fresnel_dielectric`]: crate::optics::fresnel_dielectric
//! [`reflect`]: crate::optics::reflect
//! [`refract`]: crate::optics::refract
//! [`spawn`]: super::spawn
//! [`offset_ray_origin`]: prism_math::offset_ray_origin

use super::vec3x4::Vec3x4;
use prism_bvh::F32x4;
use prism_math::Vec3;

/// A dielectric hit as the split needs it: the incoming direction, the point, its unit
/// geometric (outward) and shading normals, and the material's index of refraction.
#[derive(Clone, Copy, Debug)]
pub(super) struct DielectricHit {
    pub dir: Vec3,
    pub p: Vec3,
    pub ng: Vec3,
    pub ns: Vec3,
    pub ior: f32,
}

/// Four [`DielectricHit`]s as lanes (structure of arrays, per coordinate the four hits'), so
/// that [`split4`] loads whole vectors. Filled lane by lane ([`DielectricHits4::set`]); a
/// lane never set holds whatever it held (its split is computed and ignored).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct DielectricHits4 {
    dir: [[f32; 4]; 3],
    p: [[f32; 4]; 3],
    ng: [[f32; 4]; 3],
    ns: [[f32; 4]; 3],
    ior: [f32; 4],
}

impl DielectricHits4 {
    /// Writes `hit` into lane `k` (`k < 4`).
    #[inline(always)]
    pub fn set(&mut self, k: usize, hit: &DielectricHit) {
        let put = |lanes: &mut [[f32; 4]; 3], v: Vec3| {
            lanes[0][k] = v.x;
            lanes[1][k] = v.y;
            lanes[2][k] = v.z;
        };
        put(&mut self.dir, hit.dir);
        put(&mut self.p, hit.p);
        put(&mut self.ng, hit.ng);
        put(&mut self.ns, hit.ns);
        self.ior[k] = hit.ior;
    }
}

/// One hit's split: whether the ray enters, `Fr`, and the children's origins and directions
/// (the transmitted one `None` under total internal reflection).
#[cfg(test)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Split {
    pub entering: bool,
    pub fr: f32,
    pub reflected: (Vec3, Vec3),
    pub refracted: Option<(Vec3, Vec3)>,
}

/// Four splits as the lanes left them: per lane bit `i` whether hit `i` enters and whether it
/// is totally reflected (no refracted child), `Fr`, and the children's origins and directions
/// per coordinate.
pub(super) struct Splits4 {
    pub entering: u32,
    pub tir: u32,
    pub fr: F32x4,
    /// Reflected origin, reflected direction, refracted origin, refracted direction.
    pub vectors: [[[f32; 4]; 3]; 4],
}

impl Splits4 {
    /// Lane `i`'s split.
    #[cfg(test)]
    pub fn lane(&self, i: usize) -> Split {
        let v = |k: usize| {
            let [x, y, z] = &self.vectors[k];
            Vec3::new(x[i], y[i], z[i])
        };
        Split {
            entering: self.entering & (1 << i) != 0,
            fr: self.fr.to_array()[i],
            reflected: (v(0), v(1)),
            refracted: (self.tir & (1 << i) == 0).then(|| (v(2), v(3))),
        }
    }
}

/// The four splits of `hits`, lane by lane. Not inlined: inlined into its caller's loop the
/// earlier, gathering version cost ~20 M instructions more per default-scene frame
/// (callgrind).
#[inline(never)]
pub(super) fn split4(hits: &DielectricHits4) -> Splits4 {
    split4_lanes(hits)
}

/// [`split4`] compiled for AVX2: the same SSE operations in VEX form (three operands, no
/// register copies), the lane selects as `blendvps`; the same IEEE results (Rust never
/// contracts a product and a sum into an FMA).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) fn split4_avx2(hits: &DielectricHits4) -> Splits4 {
    split4_lanes(hits)
}

/// The body of [`split4`].
#[inline(always)]
fn split4_lanes(hits: &DielectricHits4) -> Splits4 {
    let d = Vec3x4::load(&hits.dir);
    let ng = Vec3x4::load(&hits.ng);
    let ns = Vec3x4::load(&hits.ns);
    let p = Vec3x4::load(&hits.p);
    let ior = F32x4::new(hits.ior);
    let (zero, one) = (F32x4::splat(0.0), F32x4::splat(1.0));
    // `entering = d·ng < 0`; `n = ±ns`, `η = 1/ior` or `ior`.
    let entering = d.dot(ng).lt(zero);
    let n = Vec3x4::select(entering, ns, ns.neg());
    let eta = entering.select(one / ior, ior);
    // `(−d·n).clamp(0, 1)` (a NaN stays NaN, as `f32::clamp`); `fresnel_sp` clamps it again,
    // which gives the same bits (a clamped value, `−0` and NaN included, is its own clamp).
    let d_dot_n = d.dot(n);
    let cos_i = -d_dot_n;
    let cos_i = cos_i.lt(zero).select(zero, cos_i);
    let cos_i = cos_i.gt(one).select(one, cos_i);
    // `fresnel_sp`: `sin²θt = η²(1 − cos²θi)`; both reflectances 1 where it is ≥ 1.
    let eta2 = eta * eta;
    let sin2_t = eta2 * (one - cos_i * cos_i);
    let cos_t = (one - sin2_t).sqrt();
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (eta * cos_t - cos_i) / (eta * cos_t + cos_i);
    let half = F32x4::splat(0.5);
    let fr = sin2_t
        .ge(one)
        .select(half * (one + one), half * (rs * rs + rp * rp));
    // `reflect`: `d − (2·(d·n))·n`.
    let twice = F32x4::splat(2.0) * d_dot_n;
    let r = Vec3x4 {
        x: d.x - twice * n.x,
        y: d.y - twice * n.y,
        z: d.z - twice * n.z,
    };
    // `refract`: `c = −d·n`, `k = 1 − η²(1 − c²)`, none where `k < 0`, else
    // `η·d + (η·c − √k)·n`.
    let c = -d_dot_n;
    let k = one - eta2 * (one - c * c);
    let tir = k.lt(zero);
    let m = eta * c - k.sqrt();
    let t = Vec3x4 {
        x: eta * d.x + m * n.x,
        y: eta * d.y + m * n.y,
        z: eta * d.z + m * n.z,
    };
    // `spawn`: the origin offset along `ng` when the direction leaves on its side
    // (`dir·ng ≥ 0`), else along `−ng`.
    let side = |dir: Vec3x4| Vec3x4::select(dir.dot(ng).ge(zero), ng, ng.neg());
    let r_origin = p.offset(side(r));
    let t_origin = p.offset(side(t));
    Splits4 {
        entering: entering.bitmask(),
        tir: tir.bitmask(),
        fr,
        vectors: [
            r_origin.to_arrays(),
            r.to_arrays(),
            t_origin.to_arrays(),
            t.to_arrays(),
        ],
    }
}

/// The lanes (bits) where `admit`'s weight test cuts a ray of path weight `w` (channels r, g,
/// b as x, y, z): `w.max_channel() < min_weight` with [`f32::max`]'s NaN rule (a NaN channel
/// is passed over; all three NaN give NaN, never below). For a limit that is not NaN that is
/// "no channel reaches the limit and some channel is a number"; `x < NaN` holds nowhere.
#[inline(always)]
pub(super) fn below_min_weight(w: Vec3x4, min_weight: f32) -> u32 {
    if min_weight.is_nan() {
        return 0;
    }
    let m = F32x4::splat(min_weight);
    let reaches = w.x.ge(m).or(w.y.ge(m)).or(w.z.ge(m));
    let number = w.x.eq(w.x).or(w.y.eq(w.y)).or(w.z.eq(w.z));
    number.and_not(reaches).bitmask()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::{fresnel_dielectric, reflect, refract};
    use crate::test_rng::{uniform, unit};
    use crate::world::SurfaceHit;
    use prism_math::{Rgb, Vec2};

    /// The scalar split, with the functions the wavefront's scalar case calls.
    fn scalar(h: &DielectricHit) -> Split {
        let surf = SurfaceHit {
            p: h.p,
            ng: h.ng,
            ns: h.ns,
            uv: Vec2::ZERO,
            material: 0,
            p_error: Vec3::ZERO,
        };
        let spawn = |dir: Vec3| {
            let n = if dir.dot(surf.ng) >= 0.0 {
                surf.ng
            } else {
                -surf.ng
            };
            (surf.origin(n), dir)
        };
        let entering = h.dir.dot(h.ng) < 0.0;
        let n = if entering { h.ns } else { -h.ns };
        let eta = if entering { 1.0 / h.ior } else { h.ior };
        let cos_i = (-h.dir.dot(n)).clamp(0.0, 1.0);
        Split {
            entering,
            fr: fresnel_dielectric(cos_i, eta),
            reflected: spawn(reflect(h.dir, n)),
            refracted: refract(h.dir, n, eta).map(spawn),
        }
    }

    fn bits(s: &Split) -> (bool, u32, [u32; 6], Option<[u32; 6]>) {
        let pair = |(o, d): (Vec3, Vec3)| {
            let (o, d) = (o.to_array(), d.to_array());
            [o[0], o[1], o[2], d[0], d[1], d[2]].map(f32::to_bits)
        };
        (
            s.entering,
            s.fr.to_bits(),
            pair(s.reflected),
            s.refracted.map(pair),
        )
    }

    fn assert_lanes(hits: &[DielectricHit]) -> (usize, usize) {
        let (mut inside, mut tir) = (0, 0);
        // One block reused, as the wavefront does: a short group's other lanes hold the
        // previous group's hits (zeros at first), computed and ignored.
        let mut block = DielectricHits4::default();
        for group in hits.chunks(4) {
            for (k, h) in group.iter().enumerate() {
                block.set(k, h);
            }
            let lanes = split4(&block);
            #[cfg(target_arch = "x86_64")]
            // SAFETY: called only where the CPU has AVX2 (just detected).
            let avx2 =
                std::arch::is_x86_feature_detected!("avx2").then(|| unsafe { split4_avx2(&block) });
            #[cfg(not(target_arch = "x86_64"))]
            let avx2: Option<Splits4> = None;
            for (i, h) in group.iter().enumerate() {
                let want = scalar(h);
                assert_eq!(bits(&lanes.lane(i)), bits(&want), "{h:?}");
                if let Some(avx2) = &avx2 {
                    assert_eq!(bits(&avx2.lane(i)), bits(&want), "AVX2: {h:?}");
                }
                inside += usize::from(!want.entering);
                tir += usize::from(want.refracted.is_none());
            }
        }
        (inside, tir)
    }

    /// Random hits on spheres (points anywhere, some within 1/32 of an axis plane, the
    /// switch of the offset), from outside and inside, several indices of refraction.
    #[test]
    fn random_hits_split_as_the_scalar_code_bit_for_bit() {
        let mut state = 0x0123_4567_89AB_CDEFu64;
        let hits: Vec<DielectricHit> = (0..6000)
            .map(|i| {
                let ng = unit(&mut state);
                let scale = [4.0, 0.05, 1e4][i % 3];
                let p =
                    scale * (2.0 * Vec3::new(uniform(&mut state), uniform(&mut state), 0.5) - 1.0);
                let ns = if i % 4 == 0 {
                    ng
                } else {
                    (ng + 0.3 * unit(&mut state)).normalize()
                };
                DielectricHit {
                    dir: unit(&mut state),
                    p,
                    ng,
                    ns,
                    ior: [1.5, 1.33, 2.4, 1.0][i % 4],
                }
            })
            .collect();
        let mut counted = (0, 0);
        for len in [
            hits.len(),
            hits.len() - 1,
            hits.len() - 2,
            hits.len() - 3,
            1,
            2,
            3,
        ] {
            let (inside, tir) = assert_lanes(&hits[..len]);
            counted = (counted.0.max(inside), counted.1.max(tir));
        }
        // Rays inside the glass and totally reflected ones were both compared.
        assert!(counted.0 > 1000 && counted.1 > 100, "{counted:?}");
    }

    #[test]
    fn edge_cases_split_as_the_scalar_code() {
        let at = |dir: Vec3, ns: Vec3| DielectricHit {
            dir,
            p: Vec3::new(0.0, -0.0, 1.0 / 32.0),
            ng: Vec3::Y,
            ns,
            ior: 1.5,
        };
        let hits = [
            // Normal incidence from both sides, grazing, exactly in the plane.
            at(-Vec3::Y, Vec3::Y),
            at(Vec3::Y, Vec3::Y),
            at(Vec3::new(1.0, -1e-7, 0.0).normalize(), Vec3::Y),
            at(Vec3::X, Vec3::Y),
            // Shading normal tilted past the direction: cosθi clamped to 0.
            at(Vec3::new(0.6, -0.8, 0.0), Vec3::new(0.8, 0.6, 0.0)),
            // Just past the critical angle from inside.
            at(Vec3::new(0.75, 0.661_437_8, 0.0), Vec3::Y),
        ];
        assert_lanes(&hits);
        for h in &hits {
            assert_lanes(std::slice::from_ref(h));
        }
    }

    /// The lane weight test against `admit`'s scalar one, on weights with NaN, infinite,
    /// signed-zero channels and channels equal to the limit, under several limits (NaN too).
    #[test]
    fn weight_lanes_cut_as_admit_does() {
        let mut state = 0x5DEE_CE66_D1CE_4E5Bu64;
        let special = [f32::NAN, f32::INFINITY, -0.0, 0.0, 0.05, 0.01, 1.0, -1.0];
        let channel = |state: &mut u64| {
            let u = uniform(state);
            if u < 0.4 {
                special[(uniform(state) * special.len() as f32) as usize % special.len()]
            } else {
                0.1 * uniform(state)
            }
        };
        let mut cuts = [0usize; 2];
        for min_weight in [0.0, 0.01, 0.05, -1.0, f32::INFINITY, f32::NAN] {
            for _ in 0..2000 {
                let w: [Rgb; 4] = std::array::from_fn(|_| {
                    Rgb::new(
                        channel(&mut state),
                        channel(&mut state),
                        channel(&mut state),
                    )
                });
                let lanes = Vec3x4 {
                    x: F32x4::new(w.map(|c| c.r)),
                    y: F32x4::new(w.map(|c| c.g)),
                    z: F32x4::new(w.map(|c| c.b)),
                };
                let got = below_min_weight(lanes, min_weight);
                for (i, c) in w.iter().enumerate() {
                    let want = c.max_channel() < min_weight;
                    assert_eq!(got & (1 << i) != 0, want, "{c:?} against {min_weight}");
                    cuts[usize::from(want)] += 1;
                }
            }
        }
        // Both answers were compared many times.
        assert!(cuts[0] > 1000 && cuts[1] > 1000, "{cuts:?}");
    }
}
