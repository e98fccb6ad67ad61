//! Whitted's integrator ("An Improved Illumination Model for Shaded Display", CACM 1980), in
//! the lecture's form with physically based units:
//!
//! - diffuse: `L = Σ_lights ρ/π · E_light · cosθ`, one shadow ray per light, blocked by any
//!   geometry (glass included);
//! - mirror: `L = tint · L(reflected ray)`, no direct light;
//! - partially specular (specularity s): `L = s · ρ · L(reflected) + (1 − s) · L_diffuse`;
//! - dielectric: `L = Fr · L(reflected) + (1 − Fr) · L(transmitted)` with exact Fresnel, total
//!   internal reflection when Snell has no solution;
//! - a ray travelling inside a dielectric is attenuated by Beer's law over its length;
//! - thin-walled dielectrics, BLEND coverage and emissive surfaces: the `straight` submodule.
//!
//! The same integrator traced breadth first, for batches of camera rays: [`Wavefront`].
//!
//! Recursion stops at the depth limit or when a ray's weight (the largest channel of the
//! product of the factors along its path) falls below the threshold (lecture, question 5).

mod dielectric_lanes;
mod point_light_lanes;
mod straight;
mod vec3x4;
mod wavefront;

pub use wavefront::Wavefront;

use super::TraceStats;
use super::recorder::{Cut, NoRecorder, Recorder, Term};
use crate::optics::{beer_transmittance, fresnel_dielectric, reflect, refract};
use crate::see_through::ShadowRule;
use crate::world::{SurfaceHit, World};
use prism_core::{Material, RayKind, RenderSettings};
use prism_math::{Ray, Rgb, Vec3};
use std::f32::consts::FRAC_1_PI;

/// The Whitted integrator over a world, with its recursion limits.
pub struct Whitted<'a> {
    world: &'a World,
    max_depth: u32,
    min_weight: f32,
    shadows: ShadowRule,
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
            shadows: ShadowRule::new(world, settings.glass_shadows),
        }
    }

    /// Radiance arriving along the primary ray `ray` (counted as a primary ray).
    pub fn radiance(&self, ray: &Ray, stats: &mut TraceStats) -> Rgb {
        self.radiance_recorded(ray, stats, &mut NoRecorder)
    }

    /// [`Whitted::radiance`], telling `rec` everything it does (the ray tree of `prism
    /// explain`); with [`NoRecorder`] this is exactly `radiance`.
    pub fn radiance_recorded<R: Recorder>(
        &self,
        ray: &Ray,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> Rgb {
        stats.rays.primary += 1;
        self.trace(ray, RayKind::Primary, 0, Rgb::WHITE, None, stats, rec)
    }

    /// Radiance along `ray` at recursion `depth`, whose contribution to the pixel is scaled by
    /// `weight`, travelling through `medium`, of kind `kind` (for `rec`).
    #[allow(clippy::too_many_arguments)]
    fn trace<R: Recorder>(
        &self,
        ray: &Ray,
        kind: RayKind,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> Rgb {
        stats.max_depth_reached = stats.max_depth_reached.max(depth);
        rec.ray(kind, ray, depth, weight, medium);
        let Some(hit) = self.world.accel.closest_hit(ray) else {
            let l = self.world.escaped(ray.dir);
            rec.miss(l);
            rec.end(l);
            return l;
        };
        let transmittance = medium.map_or(Rgb::WHITE, |sigma| beer_transmittance(sigma, hit.t));
        let weight = weight * transmittance;
        let surf = self.world.surface(ray, &hit);
        rec.hit(&hit, &surf, transmittance);
        let coverage = self.coverage(&surf);
        let l = match self.world.materials[surf.material as usize] {
            // Not there at all (BLEND coverage 0): only what lies behind shows.
            _ if coverage == 0.0 => Rgb::BLACK,
            Material::Diffuse { albedo } => {
                let rho = self.world.albedo(&albedo, &surf);
                let l = self.direct_diffuse(&surf, ray, rho, stats, rec);
                rec.term(Rgb::WHITE, Term::Direct);
                l
            }
            Material::Mirror { tint, .. } => {
                let reflected =
                    self.reflected(ray, &surf, depth, weight * tint, medium, stats, rec);
                rec.term(tint, Term::Secondary);
                tint * reflected
            }
            Material::PartialSpecular {
                albedo,
                specularity,
                roughness,
                metallic_roughness,
            } => {
                let rho = self.world.albedo(&albedo, &surf);
                let (s, _) =
                    self.world
                        .specular(specularity, roughness, &metallic_roughness, &surf);
                let mirror = s * rho;
                let mut l = Rgb::BLACK;
                if s > 0.0 {
                    l += mirror
                        * self.reflected(ray, &surf, depth, weight * mirror, medium, stats, rec);
                    rec.term(mirror, Term::Secondary);
                }
                if s < 1.0 {
                    l += (1.0 - s) * self.direct_diffuse(&surf, ray, rho, stats, rec);
                    rec.term(Rgb::splat(1.0 - s), Term::Direct);
                }
                l
            }
            Material::Dielectric {
                ior, absorption, ..
            } => self.dielectric(
                ray, &surf, depth, weight, medium, ior, absorption, stats, rec,
            ),
            Material::ThinDielectric { ior, tint, .. } => {
                self.thin_dielectric(ray, &surf, depth, weight, medium, ior, tint, stats, rec)
            }
        };
        let l = self.emitted_and_behind(
            ray, &surf, l, coverage, kind, depth, weight, medium, stats, rec,
        );
        let l = transmittance * l;
        rec.end(l);
        l
    }

    /// Diffuse reflection of direct light: `Σ ρ/π · E · cosθ` over the lights that the
    /// shadow rays find unblocked. The surface is two-sided: it is lit on the side the ray
    /// came from.
    fn direct_diffuse<R: Recorder>(
        &self,
        surf: &SurfaceHit,
        ray: &Ray,
        rho: Rgb,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> Rgb {
        rec.direct(rho);
        if rho.is_black() {
            rec.direct_done(Rgb::BLACK);
            return Rgb::BLACK;
        }
        let facing = surf.facing(ray.dir);
        let (ng, ns) = (facing * surf.ng, facing * surf.ns);
        let origin = surf.origin(ng);
        let mut e = Rgb::BLACK;
        for (index, light) in self.world.lights.iter().enumerate() {
            let Some(ls) = crate::light::sample_light(light, surf.p) else {
                rec.light_skipped(index, None);
                continue;
            };
            let cos = ns.dot(ls.wi);
            if cos <= 0.0 || ng.dot(ls.wi) <= 0.0 {
                rec.light_skipped(index, Some((&ls, cos)));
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
            let shadow = shadow.at_time(ray.time);
            let (ls, blocked) = self.shadow(&shadow, ls);
            rec.shadow(index, &shadow, &ls, cos, blocked);
            if !blocked {
                e += ls.irradiance * cos;
            }
        }
        if !self.world.point_emitters.is_empty() {
            e += self.emitters_direct(surf.p, origin, ng, ns, ray.time, stats, rec);
        }
        let l = rho * FRAC_1_PI * e;
        rec.direct_done(l);
        l
    }

    /// Whether a secondary ray of `weight` at `depth + 1` should be traced; counts the ones
    /// that are not.
    fn admit<R: Recorder>(
        &self,
        kind: RayKind,
        depth: u32,
        weight: Rgb,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> bool {
        if depth >= self.max_depth {
            stats.cut_by_depth += 1;
            rec.cut(kind, Cut::Depth, weight);
            false
        } else if weight.max_channel() < self.min_weight {
            stats.cut_by_weight += 1;
            rec.cut(kind, Cut::Weight, weight);
            false
        } else {
            true
        }
    }

    /// Radiance along the mirror reflection of `ray` at `surf` (same medium).
    #[allow(clippy::too_many_arguments)]
    fn reflected<R: Recorder>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> Rgb {
        if !self.admit(RayKind::Reflection, depth, weight, stats, rec) {
            return Rgb::BLACK;
        }
        let facing = surf.facing(ray.dir);
        let dir = reflect(ray.dir, facing * surf.ns);
        let r = spawn(surf, dir, ray.time);
        stats.rays.reflection += 1;
        self.trace(
            &r,
            RayKind::Reflection,
            depth + 1,
            weight,
            medium,
            stats,
            rec,
        )
    }

    /// `fr` times the radiance along the mirror reflection of `ray` about `n` at `surf` — the
    /// reflected part of a dielectric, which stays on the side the ray came from, in its
    /// medium — with its term recorded; black when `fr` is 0 or [`Whitted::admit`] cuts it.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(super) fn fresnel_reflection<R: Recorder>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        n: Vec3,
        fr: f32,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> Rgb {
        if fr > 0.0 && self.admit(RayKind::Reflection, depth, weight * fr, stats, rec) {
            let r = spawn(surf, reflect(ray.dir, n), ray.time);
            stats.rays.reflection += 1;
            let lr = self.trace(
                &r,
                RayKind::Reflection,
                depth + 1,
                weight * fr,
                medium,
                stats,
                rec,
            );
            rec.term(Rgb::splat(fr), Term::Secondary);
            fr * lr
        } else {
            Rgb::BLACK
        }
    }

    /// A smooth dielectric interface: which side the ray comes from follows from the geometric
    /// normal; Fresnel splits the ray; the transmitted ray enters (or leaves) the medium.
    #[allow(clippy::too_many_arguments)]
    fn dielectric<R: Recorder>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        ior: f32,
        absorption: Rgb,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> Rgb {
        let entering = ray.dir.dot(surf.ng) < 0.0;
        let n = if entering { surf.ns } else { -surf.ns };
        let eta = if entering { 1.0 / ior } else { ior };
        let cos_i = (-ray.dir.dot(n)).clamp(0.0, 1.0);
        let fr = fresnel_dielectric(cos_i, eta);
        let ft = 1.0 - fr;
        rec.dielectric(entering, ior, eta, cos_i, fr, ft);
        let mut l = self.fresnel_reflection(ray, surf, n, fr, depth, weight, medium, stats, rec);
        if ft > 0.0 && self.admit(RayKind::Refraction, depth, weight * ft, stats, rec) {
            // fr < 1, so Snell has a solution; fall back to none on rounding at the boundary.
            if let Some(dir) = refract(ray.dir, n, eta) {
                let t = spawn(surf, dir, ray.time);
                let inside = if entering { Some(absorption) } else { None };
                stats.rays.refraction += 1;
                let lt = self.trace(
                    &t,
                    RayKind::Refraction,
                    depth + 1,
                    weight * ft,
                    inside,
                    stats,
                    rec,
                );
                l += ft * lt;
                rec.term(Rgb::splat(ft), Term::Secondary);
            }
        }
        l
    }
}

/// A ray leaving `surf` in direction `dir` at instant `time` (that of the ray that arrived),
/// its origin offset to the side `dir` goes ([`SurfaceHit::origin`]). Always inlined, so
/// that the ray it makes reaches the trace in registers, not through memory.
#[inline(always)]
fn spawn(surf: &SurfaceHit, dir: Vec3, time: f32) -> Ray {
    let n = if dir.dot(surf.ng) >= 0.0 {
        surf.ng
    } else {
        -surf.ng
    };
    Ray::new(surf.origin(n), dir).at_time(time)
}
