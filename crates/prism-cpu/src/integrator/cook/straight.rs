//! The `cook` integrator's handling of what lets light straight through (thin-walled
//! dielectrics, BLEND coverage; [`crate::see_through`]): the same split as the Whitted
//! integrator's for smooth thin walls and coverage, and a rough thin wall approximated as in
//! the glTF KHR_materials_transmission specification — its transmission lobe is its
//! reflection lobe mirrored through the surface onto the far side.

use super::{Cook, Medium, Microfacet, draw_microfacet, spawn};
use crate::integrator::TraceStats;
use crate::optics::reflect;
use crate::sampler::Sampler;
use crate::see_through::{ShadowRule, coverage, shadow_transmittance, slab_reflectance};
use crate::world::SurfaceHit;
use prism_math::{Ray, Rgb, Vec3};

/// A thin-walled dielectric's parameters.
pub(super) struct ThinWall {
    /// Refractive index of the slab.
    pub ior: f32,
    /// Colour of what it passes.
    pub tint: Rgb,
    /// Perceptual roughness of both faces.
    pub roughness: f32,
}

impl Cook<'_> {
    /// The BLEND coverage of the surface at `surf` (1 when no material blends).
    #[inline]
    pub(super) fn coverage(&self, surf: &SurfaceHit) -> f32 {
        if self.world.blend.is_empty() {
            1.0
        } else {
            coverage(self.world, surf)
        }
    }

    /// The fraction of light that reaches the end of the shadow segment `shadow`: 0 or 1 by
    /// the plain occlusion test, unless the scene has surfaces that let light straight
    /// through ([`shadow_transmittance`]).
    #[inline]
    pub(super) fn visibility(&self, shadow: &Ray) -> Rgb {
        if let ShadowRule::SeeThrough { solid_glass } = self.shadows {
            shadow_transmittance(self.world, shadow, solid_glass)
        } else if self.world.accel.any_hit(shadow) {
            Rgb::BLACK
        } else {
            Rgb::WHITE
        }
    }

    /// `l` (the radiance of the surface at `surf`, emission included) blended with what lies
    /// behind it by its coverage `c`: `c·l + (1 − c)·L(behind)`, the ray going on straight
    /// through as a new generation.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn behind<S: Sampler>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        l: Rgb,
        c: f32,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        sampler: &mut S,
        stats: &mut TraceStats,
    ) -> Rgb {
        let pass = 1.0 - c;
        let mut behind = Rgb::BLACK;
        if self.admit(depth, weight * pass, stats) {
            let through = spawn(surf, ray.dir, ray.time);
            stats.rays.refraction += 1;
            behind = self.trace(
                &through,
                depth + 1,
                weight * pass,
                medium,
                None,
                sampler,
                stats,
            );
        }
        c * l + pass * behind
    }

    /// A thin-walled dielectric. Smooth: reflection `R_slab` and straight transmission
    /// `(1 − R_slab)·tint`, both traced (the Whitted integrator's split). Rough: a GGX visible
    /// normal `m` is drawn for `ωo`; with probability `R_slab(ωo·m)` the ray reflects about
    /// `m`, else it leaves along that reflection mirrored through the tangent plane (straight
    /// on for `m = n`), tinted; either way the weight is `G2/G1`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn thin_dielectric<S: Sampler>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        wall: &ThinWall,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        sampler: &mut S,
        stats: &mut TraceStats,
    ) -> Rgb {
        let (ng, ns) = if ray.dir.dot(surf.ng) < 0.0 {
            (surf.ng, surf.ns)
        } else {
            (-surf.ng, -surf.ns)
        };
        if wall.roughness == 0.0 {
            let cos_i = (-ray.dir.dot(ns)).clamp(0.0, 1.0);
            let fr = slab_reflectance(cos_i, wall.ior);
            let passed = (1.0 - fr) * wall.tint;
            let mut l = Rgb::BLACK;
            if fr > 0.0 && self.admit(depth, weight * fr, stats) {
                let r = spawn(surf, reflect(ray.dir, ns), ray.time);
                stats.rays.reflection += 1;
                l += fr * self.trace(&r, depth + 1, weight * fr, medium, None, sampler, stats);
            }
            if !passed.is_black() && self.admit(depth, weight * passed, stats) {
                let t = spawn(surf, ray.dir, ray.time);
                stats.rays.refraction += 1;
                l += passed
                    * self.trace(&t, depth + 1, weight * passed, medium, None, sampler, stats);
            }
            return l;
        }
        let Some(Microfacet {
            frame,
            ggx,
            wo,
            m,
            cos_om,
            u_choice,
        }) = draw_microfacet(ray.dir, ng, ns, wall.roughness, sampler)
        else {
            return Rgb::BLACK;
        };
        let wr = reflect(-wo, m);
        if wr.z <= 0.0 {
            // Below the macro surface: this single-scattering model absorbs it.
            return Rgb::BLACK;
        }
        let lobe = ggx.g2(wo, wr) / ggx.g1(wo);
        let fr = slab_reflectance(cos_om.min(1.0), wall.ior);
        let (wi, factor) = if u_choice < fr {
            (wr, Rgb::splat(lobe))
        } else {
            (Vec3::new(wr.x, wr.y, -wr.z), lobe * wall.tint)
        };
        let dir = frame.to_world(wi);
        let reflection = wi.z > 0.0;
        if (dir.dot(ng) > 0.0) != reflection {
            return Rgb::BLACK;
        }
        let weight = weight * factor;
        if !self.admit(depth, weight, stats) {
            return Rgb::BLACK;
        }
        if reflection {
            stats.rays.reflection += 1;
        } else {
            stats.rays.refraction += 1;
        }
        let r = spawn(surf, dir, ray.time);
        factor * self.trace(&r, depth + 1, weight, medium, None, sampler, stats)
    }
}
