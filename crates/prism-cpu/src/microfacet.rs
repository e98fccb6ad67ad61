//! The GGX (Trowbridge–Reitz) microfacet distribution, for glossy reflection and
//! translucency: Walter et al., "Microfacet Models for Refraction through Rough Surfaces",
//! EGSR 2007; Heitz, "Understanding the Masking-Shadowing Function", JCGT 3(2), 2014; Heitz,
//! "Sampling the GGX Distribution of Visible Normals", JCGT 7(4), 2018.
//!
//! Directions are in the local shading frame: the macro normal is +Z. `alpha` is the GGX
//! width, `alpha = roughness²` (the glTF/Disney remapping); `alpha → 0` is a perfect mirror.

use prism_math::{Vec2, Vec3};
use std::f32::consts::PI;

/// An isotropic GGX distribution of microfacet normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    /// Width α > 0.
    pub alpha: f32,
}

impl Ggx {
    /// The distribution for perceptual roughness `roughness ∈ [0, 1]` (α = roughness², kept
    /// above 10⁻⁴ so that the density stays finite in `f32`).
    pub fn from_roughness(roughness: f32) -> Self {
        Self {
            alpha: (roughness * roughness).max(1e-4),
        }
    }

    /// `D(h) = α² / (π ((h·n)²(α² − 1) + 1)²)` (Walter 2007, eq. 33), normalised so that
    /// `∫ D(h) (h·n) dω_h = 1`.
    pub fn d(&self, h: Vec3) -> f32 {
        if h.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let t = h.z * h.z * (a2 - 1.0) + 1.0;
        a2 / (PI * t * t)
    }

    /// Smith's Λ for GGX (Heitz 2014, eq. 72): `Λ(v) = (−1 + √(1 + α² tan²θ)) / 2`.
    pub fn lambda(&self, v: Vec3) -> f32 {
        let cos2 = v.z * v.z;
        if cos2 == 0.0 {
            return f32::INFINITY;
        }
        let tan2 = ((1.0 - cos2) / cos2).max(0.0);
        0.5 * (-1.0 + (1.0 + self.alpha * self.alpha * tan2).sqrt())
    }

    /// Smith masking `G1(v) = 1 / (1 + Λ(v))`.
    pub fn g1(&self, v: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(v))
    }

    /// Height-correlated masking-shadowing `G2(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi))`
    /// (Heitz 2014, eq. 99).
    pub fn g2(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// The density of visible normals seen from `wo`: `D_wo(h) = G1(wo) max(0, wo·h) D(h) /
    /// wo.z` (Heitz 2018, eq. 1).
    pub fn visible_d(&self, wo: Vec3, h: Vec3) -> f32 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        self.g1(wo) * wo.dot(h).max(0.0) * self.d(h) / wo.z
    }

    /// A visible normal for `wo` (with `wo.z > 0`) from `u ∈ [0,1)²` (Heitz 2018, listing 1),
    /// distributed with density [`Ggx::visible_d`].
    pub fn sample_visible_normal(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let a = self.alpha;
        // Stretch the view vector to the hemisphere configuration.
        let vh = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize();
        let len2 = vh.x * vh.x + vh.y * vh.y;
        let t1 = if len2 > 0.0 {
            Vec3::new(-vh.y, vh.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
        let p3 = (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        let nh = p1 * t1 + p2 * t2 + p3 * vh;
        // Unstretch.
        Vec3::new(a * nh.x, a * nh.y, nh.z.max(1e-7)).normalize()
    }

    /// Density, per solid angle of `wi`, of reflecting `wo` about a visible normal:
    /// `D_wo(h) / (4 |wo·h|)` with `h` the half vector (Walter 2007, eq. 14).
    pub fn reflection_pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let h = (wo + wi).normalize_or_zero();
        let cos = wo.dot(h).abs();
        if h == Vec3::ZERO || cos == 0.0 {
            return 0.0;
        }
        self.visible_d(wo, h) / (4.0 * cos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::reflect;
    use crate::sampler::{IndependentSampler, Sampler};

    /// Midpoint quadrature over the upper hemisphere in (θ, φ), fine in θ so that narrow
    /// lobes are resolved: directions with their solid angle `sinθ dθ dφ`.
    fn hemisphere_grid(nt: usize, np: usize) -> impl Iterator<Item = (Vec3, f32)> {
        let (dt, dp) = (0.5 * PI / nt as f32, 2.0 * PI / np as f32);
        (0..nt).flat_map(move |i| {
            let t = (i as f32 + 0.5) * dt;
            (0..np).map(move |j| {
                let p = (j as f32 + 0.5) * dp;
                let w = Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
                (w, t.sin() * dt * dp)
            })
        })
    }

    #[test]
    fn distribution_is_normalised_over_projected_area() {
        for alpha in [0.05f32, 0.2, 0.5, 1.0] {
            let g = Ggx { alpha };
            let total: f64 = hemisphere_grid(20000, 4)
                .map(|(h, dw)| (g.d(h) * h.z * dw) as f64)
                .sum();
            assert!((total - 1.0).abs() < 1e-3, "α={alpha}: ∫D cos = {total}");
        }
    }

    #[test]
    fn visible_normals_are_normalised_and_sampled_with_their_density() {
        let mut rng = IndependentSampler::new(1, 2, 3);
        for alpha in [0.1f32, 0.4, 0.9] {
            let g = Ggx { alpha };
            let wo = Vec3::new(0.6, 0.1, 0.79).normalize();
            let grid = || hemisphere_grid(3000, 600);
            let total: f64 = grid().map(|(h, dw)| (g.visible_d(wo, h) * dw) as f64).sum();
            assert!((total - 1.0).abs() < 2e-3, "α={alpha}: ∫D_wo = {total}");
            // The mean of h.z² over samples equals its expectation under the density.
            let expect: f64 = grid()
                .map(|(h, dw)| (h.z * h.z * g.visible_d(wo, h) * dw) as f64)
                .sum();
            let n = 200_000;
            let mean: f64 = (0..n)
                .map(|_| {
                    let h = g.sample_visible_normal(wo, rng.next_2d());
                    (h.z * h.z) as f64
                })
                .sum::<f64>()
                / n as f64;
            assert!(
                (mean - expect).abs() < 3e-3,
                "α={alpha}: {mean} vs {expect}"
            );
        }
    }

    #[test]
    fn reflection_pdf_matches_the_sampled_directions() {
        // ∫ pdf over the upper hemisphere is the fraction of sampled reflections that stay
        // above the surface (the rest are lost).
        let mut rng = IndependentSampler::new(4, 5, 6);
        for alpha in [0.1f32, 0.5] {
            let g = Ggx { alpha };
            let wo = Vec3::new(0.3, 0.0, 0.95).normalize();
            let upper: f64 = hemisphere_grid(3000, 600)
                .map(|(wi, dw)| (g.reflection_pdf(wo, wi) * dw) as f64)
                .sum();
            let n = 200_000;
            let above = (0..n)
                .filter(|_| reflect(-wo, g.sample_visible_normal(wo, rng.next_2d())).z > 0.0)
                .count() as f64
                / n as f64;
            assert!(
                (upper - above).abs() < 5e-3,
                "α={alpha}: ∫pdf {upper} vs sampled {above}"
            );
        }
    }

    /// Directional albedo of a Fresnel-one GGX conductor: E[G2/G1] over visible normals (the
    /// sampling weight of f·cos/pdf).
    fn conductor_albedo(g: &Ggx, cos_o: f32, rng: &mut IndependentSampler) -> f64 {
        let wo = Vec3::new((1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o);
        let n = 20_000;
        let mut albedo = 0.0f64;
        for _ in 0..n {
            let h = g.sample_visible_normal(wo, rng.next_2d());
            let wi = reflect(-wo, h);
            if wi.z > 0.0 {
                albedo += (g.g2(wo, wi) / g.g1(wo)) as f64;
            }
        }
        albedo / n as f64
    }

    #[test]
    fn white_conductor_never_gains_and_loses_little_at_low_roughness() {
        // A sphere seen under a uniform white environment shows the albedo averaged over its
        // projected disk, where cosθo has density 2·cosθo. Never above 1 anywhere; on
        // average at least 95 % for roughness ≤ 0.3 (the furnace bound).
        let mut rng = IndependentSampler::new(7, 0, 0);
        for (roughness, min_mean) in [(0.1f32, 0.99), (0.3, 0.95), (0.8, 0.6)] {
            let g = Ggx::from_roughness(roughness);
            let k = 20;
            let mut mean = 0.0;
            for i in 0..k {
                // Midpoint rule in cos² (uniform in projected area).
                let cos_o = ((i as f32 + 0.5) / k as f32).sqrt();
                let a = conductor_albedo(&g, cos_o, &mut rng);
                assert!(a <= 1.0 + 1e-6, "roughness {roughness}, cos {cos_o}: {a}");
                mean += a / k as f64;
            }
            assert!(
                mean >= min_mean,
                "roughness {roughness}: disk-averaged albedo {mean}"
            );
        }
    }
}
