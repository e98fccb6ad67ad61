//! The Whitted integrator's handling of what lets light straight through (thin-walled
//! dielectrics, BLEND coverage; [`crate::see_through`]) and of emissive surfaces (seen by its
//! rays, lighting diffuse surfaces as point emitters; [`crate::point_emitters`]). Scenes
//! without either take none of these paths beyond one test of an empty list or a flag.

use super::{Medium, Whitted, spawn};
use crate::integrator::TraceStats;
use crate::integrator::recorder::{Recorder, Term};
use crate::light::LightSample;
use crate::see_through::{ShadowRule, coverage, shadow_transmittance, slab_reflectance};
use crate::world::SurfaceHit;
use prism_core::RayKind;
use prism_math::{Ray, Rgb, Vec3};

impl Whitted<'_> {
    /// The BLEND coverage of the surface at `surf` (1 when no material blends).
    #[inline]
    pub(super) fn coverage(&self, surf: &SurfaceHit) -> f32 {
        if self.world.blend.is_empty() {
            1.0
        } else {
            coverage(self.world, surf)
        }
    }

    /// The shadow ray `shadow` toward a light seen as `ls`: whether it is blocked, and the
    /// light sample with its irradiance attenuated by what lets light straight through on the
    /// way ([`shadow_transmittance`]; only in scenes that have such surfaces, the others take
    /// the plain occlusion test). Always inlined: called, it took its ray through memory just
    /// after the caller computed it, and the occlusion test waited on the store.
    #[inline(always)]
    pub(super) fn shadow(&self, shadow: &Ray, ls: LightSample) -> (LightSample, bool) {
        let ShadowRule::SeeThrough { solid_glass } = self.shadows else {
            return (ls, self.world.accel.any_hit(shadow));
        };
        let t = shadow_transmittance(self.world, shadow, solid_glass);
        let ls = LightSample {
            irradiance: t * ls.irradiance,
            ..ls
        };
        (ls, t.is_black())
    }

    /// `Σ E · cosθ` of the point emitters ([`crate::world::World::point_emitters`]) at the
    /// shading point `p` (shadow rays from the offset `origin`, normals `ng`, `ns` turned to
    /// the side lit), recorded as lights numbered after the scene's lights.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn emitters_direct<R: Recorder>(
        &self,
        p: Vec3,
        origin: Vec3,
        ng: Vec3,
        ns: Vec3,
        time: f32,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> Rgb {
        let first = self.world.lights.len();
        let mut e = Rgb::BLACK;
        for (i, emitter) in self.world.point_emitters.iter().enumerate() {
            let Some(ls) = emitter.sample(p) else {
                rec.light_skipped(first + i, None);
                continue;
            };
            let cos = ns.dot(ls.wi);
            if cos <= 0.0 || ng.dot(ls.wi) <= 0.0 {
                rec.light_skipped(first + i, Some((&ls, cos)));
                continue;
            }
            stats.rays.shadow += 1;
            let to = emitter.shadow_target(p) - origin;
            let d = to.length();
            if d == 0.0 || to.dot(ls.wi) <= 0.0 {
                continue;
            }
            let shadow = Ray::segment(origin, to / d, d).at_time(time);
            let (ls, blocked) = self.shadow(&shadow, ls);
            rec.shadow(first + i, &shadow, &ls, cos, blocked);
            if !blocked {
                e += ls.irradiance * cos;
            }
        }
        e
    }

    /// The radiance `l` of the surface at `surf` (hit by `ray`, of `kind`, at `depth`, with
    /// path `weight`, in `medium`) completed by what it emits and, where its BLEND coverage
    /// `c` is below 1, blended with what lies behind it: `c·(L_e + l) + (1 − c)·L(behind)`,
    /// the ray going on straight through (a new generation, so that stacks of sheets stay
    /// bounded by the depth limit).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn emitted_and_behind<R: Recorder>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        l: Rgb,
        c: f32,
        kind: RayKind,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> Rgb {
        let l = if self.world.emission.is_empty() || c == 0.0 {
            l
        } else {
            let e = self.world.emitted(surf);
            rec.emitted(e);
            e + l
        };
        if c >= 1.0 {
            return l;
        }
        rec.coverage(c);
        let pass = 1.0 - c;
        let mut behind = Rgb::BLACK;
        if self.admit(kind, depth, weight * pass, stats, rec) {
            let through = spawn(surf, ray.dir, ray.time);
            // A ray going on through a surface is counted as transmitted.
            stats.rays.refraction += 1;
            behind = self.trace(&through, kind, depth + 1, weight * pass, medium, stats, rec);
            rec.term(Rgb::splat(pass), Term::Secondary);
        }
        c * l + pass * behind
    }

    /// A thin-walled dielectric: the slab reflects `R_slab` ([`slab_reflectance`]) and passes
    /// `(1 − R_slab) · tint` straight through, in the medium the ray is in.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn thin_dielectric<R: Recorder>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        ior: f32,
        tint: Rgb,
        stats: &mut TraceStats,
        rec: &mut R,
    ) -> Rgb {
        let n = if ray.dir.dot(surf.ng) < 0.0 {
            surf.ns
        } else {
            -surf.ns
        };
        let cos_i = (-ray.dir.dot(n)).clamp(0.0, 1.0);
        let fr = slab_reflectance(cos_i, ior);
        let ft = 1.0 - fr;
        rec.dielectric(true, ior, 1.0 / ior, cos_i, fr, ft);
        let mut l = self.fresnel_reflection(ray, surf, n, fr, depth, weight, medium, stats, rec);
        let passed = ft * tint;
        if ft > 0.0 && self.admit(RayKind::Refraction, depth, weight * passed, stats, rec) {
            let t = spawn(surf, ray.dir, ray.time);
            stats.rays.refraction += 1;
            let lt = self.trace(
                &t,
                RayKind::Refraction,
                depth + 1,
                weight * passed,
                medium,
                stats,
                rec,
            );
            l += passed * lt;
            rec.term(passed, Term::Secondary);
        }
        l
    }
}
