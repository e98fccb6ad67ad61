//! Geometric optics of the Whitted model: mirror reflection, Snell refraction, the Fresnel
//! equations for unpolarised light, and Beer's law. Conventions: `d` is the unit direction the
//! ray travels in; `n` is the unit normal on the side the ray comes from (`d·n < 0`);
//! `eta = n1/n2` is the ratio of refractive indices, the ray going from medium 1 into medium 2.

use prism_math::{Rgb, Vec3};

/// Mirror reflection, `R = D − 2(D·N)N` (the lecture, slide 13). For unit `d` and `n` the
/// result is a unit vector: reflection is an isometry.
#[inline]
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

/// Snell refraction (the lecture, slide 18; Heckbert's formulation): with `cosθ1 = −D·N`
/// and `k = 1 − η²(1 − cos²θ1)`, there is no transmitted ray when `k < 0` (total internal
/// reflection), else `T = ηD + N(η cosθ1 − √k)`, a unit vector with `n1 sinθ1 = n2 sinθ2`.
#[inline]
pub fn refract(d: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = -d.dot(n);
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    if k < 0.0 {
        return None;
    }
    Some(eta * d + (eta * cos_i - k.sqrt()) * n)
}

/// The Fresnel reflectances of a smooth dielectric interface for s- and p-polarised light,
/// given the cosine of the angle of incidence `cos_i ∈ [0, 1]` and `eta = n1/n2`
/// (Born & Wolf, *Principles of Optics*, §1.5.2; the lecture, slide 20):
///
/// `Rs = ((n1 cosθi − n2 cosθt) / (n1 cosθi + n2 cosθt))²`,
/// `Rp = ((n1 cosθt − n2 cosθi) / (n1 cosθt + n2 cosθi))²`,
/// with `cosθt = √(1 − (n1/n2 · sinθi)²)`. Past the critical angle both are 1.
#[inline]
pub fn fresnel_sp(cos_i: f32, eta: f32) -> (f32, f32) {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return (1.0, 1.0);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    // Divide through by n2: n1/n2 = eta, n2/n2 = 1.
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (eta * cos_t - cos_i) / (eta * cos_t + cos_i);
    (rs * rs, rp * rp)
}

/// Fresnel reflectance for unpolarised light, `Fr = (Rs + Rp)/2` (the mean of the two
/// polarisations, [`fresnel_sp`]); the transmitted fraction is `Ft = 1 − Fr` by conservation
/// of energy (the lecture, slide 21). 1 under total internal reflection.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let (rs, rp) = fresnel_sp(cos_i, eta);
    0.5 * (rs + rp)
}

/// Beer–Lambert attenuation over `distance` through a medium of absorption coefficient
/// `sigma_a` (per channel): `I(d) = I(0)·exp(−σa·d)` (the lecture, slide 26).
/// A clear medium (every coefficient ±0, a glass without absorption) is told by one test of
/// the coefficients' bits, white at once: the same bits as the per-channel test, which takes
/// three float comparisons of two branches each (tested).
#[inline]
pub fn beer_transmittance(sigma_a: Rgb, distance: f32) -> Rgb {
    let bits = sigma_a.r.to_bits() | sigma_a.g.to_bits() | sigma_a.b.to_bits();
    if bits & 0x7FFF_FFFF == 0 {
        return Rgb::WHITE;
    }
    beer_per_channel(sigma_a, distance)
}

/// [`beer_transmittance`] channel by channel: 1 where the coefficient is zero (so that an
/// infinite distance gives 1, not NaN), else `exp(−σa·d)`.
#[inline]
fn beer_per_channel(sigma_a: Rgb, distance: f32) -> Rgb {
    sigma_a.map(|s| if s == 0.0 { 1.0 } else { (-s * distance).exp() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(x: f32, y: f32, z: f32) -> Option<Vec3> {
        Vec3::new(x, y, z).try_normalize()
    }

    #[test]
    fn normal_incidence_glass_reflects_four_percent() {
        // ((n − 1)/(n + 1))² = (0.5/2.5)² = 0.04.
        assert!((fresnel_dielectric(1.0, 1.0 / 1.5) - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
    }

    #[test]
    fn p_term_vanishes_at_brewsters_angle() {
        for n in [1.33f32, 1.5, 2.4] {
            // Entering: tan θB = n2/n1; leaving: tan θB = n1... = 1/n.
            let theta_in = n.atan();
            let (rs, rp) = fresnel_sp(theta_in.cos(), 1.0 / n);
            assert!(rp < 1e-10, "entering n={n}: Rp={rp}");
            assert!(rs > 0.01);
            let theta_out = (1.0 / n).atan();
            let (_, rp) = fresnel_sp(theta_out.cos(), n);
            assert!(rp < 1e-10, "leaving n={n}: Rp={rp}");
        }
    }

    #[test]
    fn reflectance_goes_to_one_at_grazing_incidence() {
        assert!(fresnel_dielectric(0.0, 1.0 / 1.5) > 0.999_999);
        assert!(fresnel_dielectric(1e-4, 1.0 / 1.5) > 0.999);
        let mut last = 0.0;
        for i in (0..=100).rev() {
            let fr = fresnel_dielectric(i as f32 / 100.0, 1.0 / 1.5);
            assert!(fr >= last - 1e-6, "Fr must grow toward grazing");
            last = fr;
        }
    }

    #[test]
    fn total_internal_reflection_exactly_beyond_the_critical_angle() {
        let (n1, n2) = (1.5f32, 1.0f32);
        let critical = (n2 / n1).asin();
        let n = Vec3::Z;
        for delta in [1e-3f32, 1e-2, 0.1] {
            let below = critical - delta;
            let above = critical + delta;
            let d_below = Vec3::new(below.sin(), 0.0, -below.cos());
            let d_above = Vec3::new(above.sin(), 0.0, -above.cos());
            assert!(
                refract(d_below, n, n1 / n2).is_some(),
                "below critical by {delta}"
            );
            assert!(
                refract(d_above, n, n1 / n2).is_none(),
                "above critical by {delta}"
            );
            assert_eq!(fresnel_dielectric(above.cos(), n1 / n2), 1.0);
            assert!(fresnel_dielectric(below.cos(), n1 / n2) < 1.0);
        }
    }

    #[test]
    fn beer_law_is_exponential_per_channel() {
        let sigma = Rgb::new(0.0, 1.0, 2.0);
        let t = beer_transmittance(sigma, 0.5);
        assert_eq!(t.r, 1.0);
        assert!((t.g - (-0.5f32).exp()).abs() < 1e-7);
        assert!((t.b - (-1.0f32).exp()).abs() < 1e-7);
        let t2 = beer_transmittance(sigma, 1.0);
        assert!((t2.b - t.b * t.b).abs() < 1e-6, "I(2d) = I(d)²");
    }

    proptest! {
        #[test]
        fn reflect_keeps_unit_length_and_twice_is_identity(
            dx in -1.0f32..1.0, dy in -1.0f32..1.0, dz in -1.0f32..1.0,
            nx in -1.0f32..1.0, ny in -1.0f32..1.0, nz in -1.0f32..1.0,
        ) {
            let (Some(d), Some(n)) = (unit(dx, dy, dz), unit(nx, ny, nz)) else { return Ok(()) };
            let r = reflect(d, n);
            prop_assert!((r.length() - 1.0).abs() < 1e-5);
            prop_assert!((reflect(r, n) - d).length() < 1e-5);
            // The angle of reflection equals the angle of incidence.
            prop_assert!((r.dot(n) + d.dot(n)).abs() < 1e-5);
        }

        #[test]
        fn refract_obeys_snell_and_keeps_unit_length(
            dx in -1.0f32..1.0, dy in -1.0f32..1.0, dz in -1.0f32..1.0,
            nx in -1.0f32..1.0, ny in -1.0f32..1.0, nz in -1.0f32..1.0,
            n1 in 1.0f32..2.5, n2 in 1.0f32..2.5,
        ) {
            let (Some(d), Some(n)) = (unit(dx, dy, dz), unit(nx, ny, nz)) else { return Ok(()) };
            let n = if d.dot(n) > 0.0 { -n } else { n };
            let eta = n1 / n2;
            let sin_i = d.cross(n).length();
            match refract(d, n, eta) {
                Some(t) => {
                    prop_assert!((t.length() - 1.0).abs() < 1e-4);
                    let sin_t = t.cross(n).length();
                    prop_assert!((n1 * sin_i - n2 * sin_t).abs() < 1e-4, "Snell: {} vs {}", n1 * sin_i, n2 * sin_t);
                    // Transmitted ray continues to the far side, in the plane of incidence.
                    prop_assert!(t.dot(n) < 0.0 || sin_i > 0.999);
                    prop_assert!(t.dot(d.cross(n)).abs() < 1e-4);
                    prop_assert!(fresnel_dielectric(-d.dot(n), eta) < 1.0 + 1e-6);
                }
                None => {
                    // TIR only past the critical angle, which only exists for n1 > n2.
                    prop_assert!(n1 > n2);
                    prop_assert!(eta * sin_i > 1.0 - 1e-5);
                    prop_assert_eq!(fresnel_dielectric(-d.dot(n), eta), 1.0);
                }
            }
            let fr = fresnel_dielectric(-d.dot(n), eta);
            prop_assert!((0.0..=1.0).contains(&fr));
        }
    }

    /// A coefficient: zero of either sign, tiny, ordinary, huge, infinite or NaN.
    fn coefficient() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(0.0f32),
            Just(-0.0f32),
            Just(f32::INFINITY),
            Just(f32::NAN),
            Just(f32::MIN_POSITIVE),
            0.0f32..1e-30,
            0.0f32..5.0,
            -1.0f32..1.0,
            1e30f32..3e38,
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2048))]
        /// The clear-medium test gives the per-channel transmittance bit for bit.
        #[test]
        fn clear_media_test_is_the_per_channel_one(
            r in coefficient(), g in coefficient(), b in coefficient(),
            d in prop_oneof![Just(0.0f32), Just(f32::INFINITY), 0.0f32..100.0],
        ) {
            let sigma = Rgb::new(r, g, b);
            let bits = |c: Rgb| c.to_array().map(f32::to_bits);
            prop_assert_eq!(bits(beer_transmittance(sigma, d)), bits(beer_per_channel(sigma, d)));
        }
    }
}
