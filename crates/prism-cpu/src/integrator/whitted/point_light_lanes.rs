//! The shadow rays of one point light toward four diffuse shading points at a time, in SIMD
//! lanes ([`F32x4`]): per lane, operation for operation, what [`sample_light`] computes for a
//! [`Light::Point`](prism_core::Light::Point) followed by the wavefront's shadow-ray set-up
//! ([`shadow_ray`]), so the same bits (IEEE `+ − · / √` are exactly rounded in SSE as in
//! scalar code; glam's `dot` sums `(x·x + y·y) + z·z`, `length` is `√dot`, `v / s` divides each
//! coordinate). Tested against the scalar path on random points, remainders and edge cases.
//!
//! [`sample_light`]: crate::light::sample_light

use super::vec3x4::Vec3x4;
use crate::light::LightSample;
use prism_bvh::F32x4;
use prism_math::{Ray, Rgb, Vec3};

/// A diffuse shading point as its shadow rays need it: the point, the offset ray origin, and
/// the geometric and shading normals turned to the side lit. In C layout, twelve `f32` in a
/// row, so that [`point_light4`] loads four at a time.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(super) struct LitPoint {
    pub p: Vec3,
    pub origin: Vec3,
    pub ng: Vec3,
    pub ns: Vec3,
}

/// The shadow ray from `pt` toward the light sample `ls` and the `E · cosθ` it carries when
/// unblocked, or `None` when the light is behind either normal: the scalar form, which
/// [`point_light4`] follows lane by lane.
#[inline(always)]
pub(super) fn shadow_ray(pt: &LitPoint, ls: &LightSample) -> Option<(Ray, Rgb)> {
    let cos = pt.ns.dot(ls.wi);
    if cos <= 0.0 || pt.ng.dot(ls.wi) <= 0.0 {
        return None;
    }
    let ray = if ls.distance.is_finite() {
        // Aimed at the light from the offset origin, ending at it.
        let to = pt.p + ls.distance * ls.wi - pt.origin;
        let d = to.length();
        Ray::segment(pt.origin, to / d, d)
    } else {
        Ray::new(pt.origin, ls.wi)
    };
    Some((ray, ls.irradiance * cos))
}

/// The shadow rays of a point light at `position` of intensity `intensity` toward four
/// points, in lanes.
pub(super) struct PointLight4 {
    /// Bit `i` set where lane `i` casts a shadow ray (the light neither at the point nor
    /// behind either normal).
    pub lit: u32,
    /// Per lane, the shadow ray's direction and far end: toward the light and ending at it,
    /// or along `wi` without end where the distance is not finite ([`shadow_ray`]).
    dir: [[f32; 4]; 3],
    t_max: [f32; 4],
    /// Per lane, `E · cosθ` (red, green, blue lanes).
    pub irradiance_cos: [F32x4; 3],
}

impl PointLight4 {
    /// Lane `i`'s shadow ray from `origin` (its point's) at instant `time`; meaningful where
    /// bit `i` of [`PointLight4::lit`] is set.
    #[inline(always)]
    pub fn ray(&self, i: usize, origin: Vec3, time: f32) -> Ray {
        let [x, y, z] = &self.dir;
        Ray::segment(origin, Vec3::new(x[i], y[i], z[i]), self.t_max[i]).at_time(time)
    }
}

/// Four diffuse points in lanes, as [`point_light4`] reads them: made once per group of
/// points and level, read by every point light (whole vectors, no gather per light).
#[derive(Clone, Copy)]
pub(super) struct LitPoints4 {
    p: Vec3x4,
    origin: Vec3x4,
    ng: Vec3x4,
    ns: Vec3x4,
}

impl LitPoints4 {
    /// The four `points`' lanes; `lit` finds a point in a `T`. Pad a short group with copies
    /// of a point and ignore its lanes.
    #[inline(always)]
    pub fn load<T>(points: &[T; 4], lit: impl Fn(&T) -> &LitPoint) -> Self {
        // Each point's twelve coordinates as three rows of four (p, origin, ng, ns in C
        // layout), the four points' rows transposed into lanes.
        let rows = |r: usize| {
            let row = |pt: &LitPoint| match r {
                0 => [pt.p.x, pt.p.y, pt.p.z, pt.origin.x],
                1 => [pt.origin.y, pt.origin.z, pt.ng.x, pt.ng.y],
                _ => [pt.ng.z, pt.ns.x, pt.ns.y, pt.ns.z],
            };
            F32x4::transpose(std::array::from_fn(|k| F32x4::new(row(lit(&points[k])))))
        };
        let ([px, py, pz, ox], [oy, oz, ngx, ngy], [ngz, nsx, nsy, nsz]) =
            (rows(0), rows(1), rows(2));
        let v = |x, y, z| Vec3x4 { x, y, z };
        Self {
            p: v(px, py, pz),
            origin: v(ox, oy, oz),
            ng: v(ngx, ngy, ngz),
            ns: v(nsx, nsy, nsz),
        }
    }
}

/// For each of the four points `points`, what `sample_light(Light::Point { position,
/// intensity }, p)` and then [`shadow_ray`] give, bit for bit: `to = L − p`, `d² = to·to`
/// (none at `d² = 0`), `d = √d²`, `wi = to/d`, `E = I/d²`; `cos = ns·wi`, skipped when
/// `cos ≤ 0` or `ng·wi ≤ 0`; the segment from the origin to `p + d·wi` (an unbounded ray
/// along `wi` where `d` is not finite); `E · cos`.
#[inline(always)]
pub(super) fn point_light4(position: Vec3, intensity: Rgb, points: &LitPoints4) -> PointLight4 {
    let p = points.p;
    let to = Vec3x4 {
        x: F32x4::splat(position.x) - p.x,
        y: F32x4::splat(position.y) - p.y,
        z: F32x4::splat(position.z) - p.z,
    };
    let d2 = to.dot(to);
    let distance = d2.sqrt();
    let wi = to.div(distance);
    let cos = points.ns.dot(wi);
    let cos_g = points.ng.dot(wi);
    let zero = F32x4::splat(0.0);
    // `d2 == 0`, `cos <= 0`, `ng·wi <= 0` (each false on NaN, as the scalar tests).
    let unlit = d2.eq(zero).or(zero.ge(cos)).or(zero.ge(cos_g));
    let lit_lanes = !unlit.bitmask() & 0xF;
    let origin = points.origin;
    // `p + d·wi − origin`, then its length and direction.
    let seg = Vec3x4 {
        x: p.x + distance * wi.x - origin.x,
        y: p.y + distance * wi.y - origin.y,
        z: p.z + distance * wi.z - origin.z,
    };
    let len = seg.dot(seg).sqrt();
    // `d.is_finite()`: `|d| < ∞` (false on NaN). Elsewhere the unbounded ray along `wi`.
    let finite = distance.abs().lt(F32x4::splat(f32::INFINITY));
    let dir = Vec3x4::select(finite, seg.div(len), wi);
    let t_max = finite.select(len, F32x4::splat(f32::INFINITY));
    let irradiance_cos = [
        F32x4::splat(intensity.r) / d2 * cos,
        F32x4::splat(intensity.g) / d2 * cos,
        F32x4::splat(intensity.b) / d2 * cos,
    ];
    PointLight4 {
        lit: lit_lanes,
        dir: dir.to_arrays(),
        t_max: t_max.to_array(),
        irradiance_cos,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::sample_light;
    use crate::test_rng::{uniform, unit};
    use prism_core::Light;

    /// What the scalar path gives `pt` for the point light.
    fn scalar(position: Vec3, intensity: Rgb, pt: &LitPoint) -> Option<(Ray, Rgb)> {
        let light = Light::Point {
            position,
            intensity,
        };
        sample_light(&light, pt.p).and_then(|ls| shadow_ray(pt, &ls))
    }

    fn bits(r: &Ray, e: &Rgb) -> ([u32; 3], [u32; 3], u32, [u32; 3]) {
        (
            r.origin.to_array().map(f32::to_bits),
            r.dir.to_array().map(f32::to_bits),
            r.t_max.to_bits(),
            e.to_array().map(f32::to_bits),
        )
    }

    /// Lanes against the scalar path for groups of `points` (the last padded, as the
    /// wavefront does), bit for bit, lit lanes alike.
    fn assert_lanes(position: Vec3, intensity: Rgb, points: &[LitPoint]) -> usize {
        let mut lit_count = 0;
        for group in points.chunks(4) {
            let padded: [LitPoint; 4] = std::array::from_fn(|i| group[i.min(group.len() - 1)]);
            let lanes = point_light4(position, intensity, &LitPoints4::load(&padded, |pt| pt));
            for (i, pt) in group.iter().enumerate() {
                let want = scalar(position, intensity, pt);
                assert_eq!(lanes.lit & (1 << i) != 0, want.is_some(), "{pt:?}");
                if let Some((ray, e)) = want {
                    let got_ray = lanes.ray(i, pt.origin, 0.0);
                    let got_e = lanes.irradiance_cos.map(|c| c.to_array()[i]);
                    let got_e = Rgb::new(got_e[0], got_e[1], got_e[2]);
                    assert_eq!(bits(&got_ray, &got_e), bits(&ray, &e), "{pt:?}");
                    lit_count += 1;
                }
            }
        }
        lit_count
    }

    fn random_point(state: &mut u64, scale: f32) -> LitPoint {
        let p = scale * Vec3::new(uniform(state), uniform(state), uniform(state)) - scale / 2.0;
        let ng = unit(state);
        // A shading normal near the geometric one (sometimes the same).
        let ns = if uniform(state) < 0.3 {
            ng
        } else {
            (ng + 0.5 * unit(state)).normalize()
        };
        LitPoint {
            p,
            origin: p + 1e-4 * ng,
            ng,
            ns,
        }
    }

    #[test]
    fn random_points_get_the_scalar_shadow_rays_bit_for_bit() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let intensity = Rgb::new(100.0, 60.0, 7.5);
        let mut lit = 0;
        for (scale, n) in [(10.0, 4000), (1e-3, 1000), (1e6, 1000)] {
            let points: Vec<LitPoint> = (0..n).map(|_| random_point(&mut state, scale)).collect();
            for position in [Vec3::new(-3.0, 6.0, 4.0), Vec3::new(0.1, -0.2, 0.05)] {
                // Every remainder of a group: 1 to 3 points after whole groups.
                for len in [n, n - 1, n - 2, n - 3, 1, 2, 3] {
                    lit += assert_lanes(position, intensity, &points[..len]);
                }
            }
        }
        assert!(lit > 1000, "few lit points: {lit}");
    }

    #[test]
    fn edge_cases_follow_the_scalar_path() {
        let ng = Vec3::Y;
        let at = |p: Vec3, ns: Vec3| LitPoint {
            p,
            origin: p + Vec3::new(0.0, 1e-5, 0.0),
            ng,
            ns,
        };
        let light = Vec3::new(1.0, 2.0, 3.0);
        let points = [
            // At the light itself: no sample.
            at(light, ng),
            // The light in the tangent plane (cos = 0) and just above it.
            at(Vec3::new(0.0, 2.0, 3.0), ng),
            at(Vec3::new(0.0, 1.999_999, 3.0), ng),
            // Shading normal facing the light, geometric one away.
            at(Vec3::new(1.0, 3.0, 3.0), Vec3::new(0.0, -1.0, 0.0)),
            // So far that d² overflows: an unbounded ray (the direction NaN alike).
            at(Vec3::new(-3e38, -3e38, 0.0), ng),
            at(Vec3::new(1.0, 1.0, 3.0), ng),
            // Subnormal distance.
            at(light - Vec3::new(0.0, 1e-40, 0.0), ng),
        ];
        for p in &points {
            assert_lanes(light, Rgb::splat(50.0), std::slice::from_ref(p));
        }
        assert_lanes(light, Rgb::splat(50.0), &points);
    }
}
