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

/// One hit's split: whether the ray enters, `Fr`, and the children's origins and directions
/// (the transmitted one `None` under total internal reflection).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Split {
    pub entering: bool,
    pub fr: f32,
    pub reflected: (Vec3, Vec3),
    pub refracted: Option<(Vec3, Vec3)>,
}

/// Four splits as the lanes left them (per coordinate, the four hits'); [`Splits4::lane`]
/// reads one.
pub(super) struct Splits4 {
    entering: u32,
    tir: u32,
    fr: [f32; 4],
    /// Reflected origin, reflected direction, refracted origin, refracted direction.
    vectors: [[[f32; 4]; 3]; 4],
}

impl Splits4 {
    /// Lane `i`'s split.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> Split {
        let v = |k: usize| {
            let [x, y, z] = &self.vectors[k];
            Vec3::new(x[i], y[i], z[i])
        };
        Split {
            entering: self.entering & (1 << i) != 0,
            fr: self.fr[i],
            reflected: (v(0), v(1)),
            refracted: (self.tir & (1 << i) == 0).then(|| (v(2), v(3))),
        }
    }
}

/// The four splits of `hits` (`hit` finds a [`DielectricHit`] in a `T`), lane by lane. Pad a
/// short group with copies of a hit and ignore its lanes. Not inlined: inlined into its
/// caller's loop it cost ~20 M instructions more per default-scene frame (callgrind).
#[inline(never)]
pub(super) fn split4<T>(items: &[T; 4], hit: impl Fn(&T) -> &DielectricHit) -> Splits4 {
    let d = Vec3x4::gather(items, |h| hit(h).dir);
    let ng = Vec3x4::gather(items, |h| hit(h).ng);
    let ns = Vec3x4::gather(items, |h| hit(h).ns);
    let p = Vec3x4::gather(items, |h| hit(h).p);
    let ior = F32x4::new([
        hit(&items[0]).ior,
        hit(&items[1]).ior,
        hit(&items[2]).ior,
        hit(&items[3]).ior,
    ]);
    let (zero, one) = (F32x4::splat(0.0), F32x4::splat(1.0));
    // `entering = d·ng < 0`; `n = ±ns`, `η = 1/ior` or `ior`.
    let entering = d.dot(ng).lt(zero);
    let n = Vec3x4::select(entering, ns, ns.neg());
    let eta = entering.select(one / ior, ior);
    // `(−d·n).clamp(0, 1)` (a NaN stays NaN, as `f32::clamp`), clamped again by `fresnel_sp`.
    let d_dot_n = d.dot(n);
    let clamp = |x: F32x4| {
        let x = x.lt(zero).select(zero, x);
        x.gt(one).select(one, x)
    };
    let cos_i = clamp(clamp(-d_dot_n));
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
        fr: fr.to_array(),
        vectors: [
            r_origin.to_arrays(),
            r.to_arrays(),
            t_origin.to_arrays(),
            t.to_arrays(),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrator::whitted::vec3x4::test_rng::{uniform, unit};
    use crate::optics::{fresnel_dielectric, reflect, refract};
    use crate::world::SurfaceHit;
    use prism_math::Vec2;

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
        for group in hits.chunks(4) {
            let padded: [DielectricHit; 4] = std::array::from_fn(|i| group[i.min(group.len() - 1)]);
            let lanes = split4(&padded, |h| h);
            for (i, h) in group.iter().enumerate() {
                let want = scalar(h);
                assert_eq!(bits(&lanes.lane(i)), bits(&want), "{h:?}");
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
}
