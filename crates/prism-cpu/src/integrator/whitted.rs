//! Whitted's integrator ("An Improved Illumination Model for Shaded Display", CACM 1980), in
//! the lecture's form with physically based units:
//!
//! - diffuse: `L = Σ_lights ρ/π · E_light · cosθ`, one shadow ray per light, blocked by any
//!   geometry (glass included);
//! - mirror: `L = tint · L(reflected ray)`, no direct light;
//! - partially specular (specularity s): `L = s · ρ · L(reflected) + (1 − s) · L_diffuse`;
//! - dielectric: `L = Fr · L(reflected) + (1 − Fr) · L(transmitted)` with exact Fresnel, total
//!   internal reflection when Snell has no solution;
//! - a ray travelling inside a dielectric is attenuated by Beer's law over its length.
//!
//! Recursion stops at the depth limit or when a ray's weight (the largest channel of the
//! product of the factors along its path) falls below the threshold (lecture, question 5).

use super::TraceStats;
use crate::optics::{beer_transmittance, fresnel_dielectric, reflect, refract};
use crate::world::{SurfaceHit, World};
use prism_core::{Environment, Material, RenderSettings};
use prism_math::{Ray, Rgb, Vec3, offset_ray_origin};
use std::f32::consts::FRAC_1_PI;

/// The Whitted integrator over a world, with its recursion limits.
pub struct Whitted<'a> {
    world: &'a World,
    max_depth: u32,
    min_weight: f32,
}

/// The medium a ray travels through: vacuum, or the inside of a dielectric (its σa).
type Medium = Option<Rgb>;

impl<'a> Whitted<'a> {
    /// The integrator for `world` under the limits of `settings`.
    pub fn new(world: &'a World, settings: &RenderSettings) -> Self {
        Self {
            world,
            max_depth: settings.max_depth,
            min_weight: settings.min_weight,
        }
    }

    /// Radiance arriving along the primary ray `ray` (counted as a primary ray).
    pub fn radiance(&self, ray: &Ray, stats: &mut TraceStats) -> Rgb {
        stats.rays.primary += 1;
        self.trace(ray, 0, Rgb::WHITE, None, stats)
    }

    /// Radiance along `ray` at recursion `depth`, whose contribution to the pixel is scaled by
    /// `weight`, travelling through `medium`.
    fn trace(
        &self,
        ray: &Ray,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        stats: &mut TraceStats,
    ) -> Rgb {
        stats.max_depth_reached = stats.max_depth_reached.max(depth);
        let Some(hit) = self.world.accel.closest_hit(ray) else {
            return match self.world.environment {
                Environment::Constant(c) => c,
            };
        };
        let transmittance = medium.map_or(Rgb::WHITE, |sigma| beer_transmittance(sigma, hit.t));
        let weight = weight * transmittance;
        let surf = self.world.surface(ray, &hit);
        let l = match self.world.materials[surf.material as usize] {
            Material::Diffuse { albedo } => {
                self.direct_diffuse(&surf, ray, albedo.at(surf.p), stats)
            }
            Material::Mirror { tint } => {
                let reflected = self.reflected(ray, &surf, depth, weight * tint, medium, stats);
                tint * reflected
            }
            Material::PartialSpecular {
                albedo,
                specularity,
            } => {
                let rho = albedo.at(surf.p);
                let s = specularity;
                let mirror = s * rho;
                let mut l = Rgb::BLACK;
                if s > 0.0 {
                    l += mirror * self.reflected(ray, &surf, depth, weight * mirror, medium, stats);
                }
                if s < 1.0 {
                    l += (1.0 - s) * self.direct_diffuse(&surf, ray, rho, stats);
                }
                l
            }
            Material::Dielectric { ior, absorption } => {
                self.dielectric(ray, &surf, depth, weight, medium, ior, absorption, stats)
            }
        };
        transmittance * l
    }

    /// Diffuse reflection of direct light: `Σ ρ/π · E · cosθ` over the lights that the
    /// shadow rays find unblocked. The surface is two-sided: it is lit on the side the ray
    /// came from.
    fn direct_diffuse(
        &self,
        surf: &SurfaceHit,
        ray: &Ray,
        rho: Rgb,
        stats: &mut TraceStats,
    ) -> Rgb {
        if rho.is_black() {
            return Rgb::BLACK;
        }
        let facing = if ray.dir.dot(surf.ng) > 0.0 {
            -1.0
        } else {
            1.0
        };
        let (ng, ns) = (facing * surf.ng, facing * surf.ns);
        let origin = offset_ray_origin(surf.p, ng);
        let mut e = Rgb::BLACK;
        for light in &self.world.lights {
            let Some(ls) = crate::light::sample_light(light, surf.p) else {
                continue;
            };
            let cos = ns.dot(ls.wi);
            if cos <= 0.0 || ng.dot(ls.wi) <= 0.0 {
                continue;
            }
            stats.rays.shadow += 1;
            let shadow = if ls.distance.is_finite() {
                let to = surf.p + ls.distance * ls.wi - origin;
                let d = to.length();
                Ray::segment(origin, to / d, d)
            } else {
                Ray::new(origin, ls.wi)
            };
            if !self.world.accel.any_hit(&shadow) {
                e += ls.irradiance * cos;
            }
        }
        rho * FRAC_1_PI * e
    }

    /// Whether a secondary ray of `weight` at `depth + 1` should be traced; counts the ones
    /// that are not.
    fn admit(&self, depth: u32, weight: Rgb, stats: &mut TraceStats) -> bool {
        if depth >= self.max_depth {
            stats.cut_by_depth += 1;
            false
        } else if weight.max_channel() < self.min_weight {
            stats.cut_by_weight += 1;
            false
        } else {
            true
        }
    }

    /// Radiance along the mirror reflection of `ray` at `surf` (same medium).
    fn reflected(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        stats: &mut TraceStats,
    ) -> Rgb {
        if !self.admit(depth, weight, stats) {
            return Rgb::BLACK;
        }
        let facing = if ray.dir.dot(surf.ng) > 0.0 {
            -1.0
        } else {
            1.0
        };
        let dir = reflect(ray.dir, facing * surf.ns);
        let r = spawn(surf, dir);
        stats.rays.reflection += 1;
        self.trace(&r, depth + 1, weight, medium, stats)
    }

    /// A smooth dielectric interface: which side the ray comes from follows from the geometric
    /// normal; Fresnel splits the ray; the transmitted ray enters (or leaves) the medium.
    #[allow(clippy::too_many_arguments)]
    fn dielectric(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        ior: f32,
        absorption: Rgb,
        stats: &mut TraceStats,
    ) -> Rgb {
        let entering = ray.dir.dot(surf.ng) < 0.0;
        let n = if entering { surf.ns } else { -surf.ns };
        let eta = if entering { 1.0 / ior } else { ior };
        let cos_i = (-ray.dir.dot(n)).clamp(0.0, 1.0);
        let fr = fresnel_dielectric(cos_i, eta);
        let mut l = Rgb::BLACK;
        // Reflection stays on the side the ray came from, in its medium.
        if fr > 0.0 && self.admit(depth, weight * fr, stats) {
            let r = spawn(surf, reflect(ray.dir, n));
            stats.rays.reflection += 1;
            l += fr * self.trace(&r, depth + 1, weight * fr, medium, stats);
        }
        let ft = 1.0 - fr;
        if ft > 0.0 && self.admit(depth, weight * ft, stats) {
            // fr < 1, so Snell has a solution; fall back to none on rounding at the boundary.
            if let Some(dir) = refract(ray.dir, n, eta) {
                let t = spawn(surf, dir);
                let inside = if entering { Some(absorption) } else { None };
                stats.rays.refraction += 1;
                l += ft * self.trace(&t, depth + 1, weight * ft, inside, stats);
            }
        }
        l
    }
}

/// A ray leaving `surf` in direction `dir`, its origin offset to the side `dir` goes
/// (Wächter & Binder, [`offset_ray_origin`]).
#[inline]
fn spawn(surf: &SurfaceHit, dir: Vec3) -> Ray {
    let n = if dir.dot(surf.ng) >= 0.0 {
        surf.ng
    } else {
        -surf.ng
    };
    Ray::new(offset_ray_origin(surf.p, n), dir)
}
