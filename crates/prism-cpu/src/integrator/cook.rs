//! Distributed ray tracing (Cook, Porter & Carpenter, "Distributed Ray Tracing", SIGGRAPH
//! 1984): the Whitted model with every point sample replaced by an integral, each integral
//! sampled with its own dimensions of the sample's sequence.
//!
//! - pixel area (anti-aliasing), lens (depth of field) and shutter (motion blur) are sampled
//!   by the camera sample in [`crate::render`];
//! - glossy reflection and translucency: mirrors, the mirrored part of partially specular
//!   surfaces and dielectrics with roughness > 0 scatter about a microfacet normal drawn
//!   from the GGX distribution of visible normals ([`crate::microfacet`], Heitz 2018) instead
//!   of Cook's cone. With VNDF sampling the single-scattering estimator has the weight
//!   `G2(ωo, ωi) / G1(ωo) ≤ 1` times the tint (conductors) — energy never grows; for a
//!   dielectric the Fresnel term of the sampled microfacet chooses reflection or refraction
//!   (probability `Fr`), which leaves the same weight (Walter et al. 2007; Heitz 2018 §2).
//!   Radiance crossing an interface is not scaled by `η²`, as in the Whitted integrator, so
//!   that roughness 0 is exactly its glass;
//! - diffuse surfaces receive direct light only, as in Whitted's and Cook's model (no diffuse
//!   interreflection): point, spot and directional lights exactly as [`super::whitted`], and
//!   one sample of every emitter strategy ([`crate::emitters`]: each area light over its
//!   area or subtended cone, the emissive triangles by power, the environment by importance)
//!   with its shadow ray — penumbras and soft sky shadows;
//! - what emits is seen by camera, mirror and glossy rays: area lights (which are not in the
//!   BVH, [`crate::emitters::Emitters::hit`]), emissive surfaces and the environment. Diffuse
//!   surfaces spawn no rays, so nothing is counted twice there;
//! - glossy lobes gather light both ways and weight them by multiple importance sampling with
//!   the power heuristic (Veach & Guibas 1995): one light sample per emitter strategy, and the
//!   reflected ray, whose emitter hit (area light, emissive surface, sky) is weighted against
//!   the density with which the lights would have sampled its direction. Point, spot and
//!   directional lights give glossy highlights by light sampling alone.
//!
//! - thin-walled dielectrics and BLEND coverage let light straight through (camera rays and
//!   shadow rays alike): the `straight` submodule.
//!
//! With the pixel centre, aperture 0, a closed shutter, roughness 0 and point lights, every
//! branch here is the Whitted integrator's, so `cook` reduces to `whitted`.

mod straight;

use super::TraceStats;
use crate::accel::Hit;
use crate::microfacet::Ggx;
use crate::optics::{beer_transmittance, fresnel_dielectric, reflect, refract};
use crate::sampler::Sampler;
use crate::see_through::ShadowRule;
use crate::world::{SurfaceHit, World};
use prism_core::{Material, RayKind, RenderSettings};
use prism_math::{Frame, Ray, Rgb, Vec3};
use std::f32::consts::FRAC_1_PI;

/// How far short of a sampled light point a shadow ray stops, relative to its length, so that
/// the emissive triangle it was sampled on does not block it.
const SHADOW_EPSILON: f32 = 1e-4;

/// The medium a ray travels through: vacuum, or the inside of a dielectric (its σa).
type Medium = Option<Rgb>;

/// Where a ray drawn from a glossy lobe left, for weighting the emission it finds against
/// light sampling (multiple importance sampling).
#[derive(Clone, Copy, Debug)]
struct LobeSample {
    /// The shading point it left.
    p: Vec3,
    /// The shading normal there, on the side it left.
    n: Vec3,
    /// The lobe's solid-angle density of its direction.
    pdf: f32,
}

/// The power heuristic `a² / (a² + b²)` (Veach & Guibas 1995, β = 2).
#[inline]
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

/// The distributed ray tracer over a world, with the recursion limits of the Whitted one.
pub struct Cook<'a> {
    world: &'a World,
    max_depth: u32,
    min_weight: f32,
    shadows: ShadowRule,
}

impl<'a> Cook<'a> {
    /// The integrator for `world` under the limits of `settings`.
    pub fn new(world: &'a World, settings: &RenderSettings) -> Self {
        Self {
            world,
            max_depth: settings.max_depth,
            min_weight: settings.min_weight,
            shadows: ShadowRule::new(world, settings.glass_shadows),
        }
    }

    /// Radiance arriving along the camera ray `ray`, drawing the dimensions of its integrals
    /// from `sampler` (counted as a primary ray).
    pub fn radiance<S: Sampler>(&self, ray: &Ray, sampler: &mut S, stats: &mut TraceStats) -> Rgb {
        stats.rays.primary += 1;
        self.trace(ray, 0, Rgb::WHITE, None, None, sampler, stats)
    }

    /// The MIS weight of emission found along a ray drawn from a glossy lobe (`from`), given
    /// the density with which light sampling from the same point picks that direction; 1 for
    /// rays that light sampling cannot produce (camera, specular, dielectric rays).
    #[inline]
    fn lobe_weight(
        &self,
        from: &Option<LobeSample>,
        light_pdf: impl FnOnce(&LobeSample) -> f32,
    ) -> f32 {
        match from {
            None => 1.0,
            Some(l) => power_heuristic(l.pdf, light_pdf(l)),
        }
    }

    /// Radiance along `ray` at recursion `depth`, whose contribution to the pixel is scaled
    /// by `weight`, travelling through `medium`; `from` when the ray was drawn from a glossy
    /// lobe.
    #[allow(clippy::too_many_arguments)]
    fn trace<S: Sampler>(
        &self,
        ray: &Ray,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        from: Option<LobeSample>,
        sampler: &mut S,
        stats: &mut TraceStats,
    ) -> Rgb {
        stats.max_depth_reached = stats.max_depth_reached.max(depth);
        let hit = self.world.accel.closest_hit(ray);
        let before = Ray {
            t_max: hit.map_or(ray.t_max, |h| h.t),
            ..*ray
        };
        let emitters = &self.world.emitters;
        if let Some(light) = emitters.hit_light(&before) {
            let w = self.lobe_weight(&from, |l| emitters.pdf(light.strategy, l.p, l.n, ray.dir));
            return medium.map_or(Rgb::WHITE, |sigma| beer_transmittance(sigma, light.t))
                * (w * light.radiance);
        }
        let Some(hit) = hit else {
            let w = match emitters.sky() {
                Some(_) => self.lobe_weight(&from, |l| {
                    emitters.pdf(emitters.strategy_count() - 1, l.p, l.n, ray.dir)
                }),
                None => 1.0,
            };
            return w * self.world.escaped(ray.dir);
        };
        let transmittance = medium.map_or(Rgb::WHITE, |sigma| beer_transmittance(sigma, hit.t));
        let weight = weight * transmittance;
        let surf = self.world.surface(ray, &hit);
        let emitted = self.world.emitted(&surf);
        let emitted = if emitted.is_black() || from.is_none() {
            emitted
        } else {
            emitted * self.emitter_weight(&from, &hit, &surf, ray)
        };
        let coverage = self.coverage(&surf);
        let l = match self.world.materials[surf.material as usize] {
            // Not there at all (BLEND coverage 0): only what lies behind shows.
            _ if coverage == 0.0 => Rgb::BLACK,
            Material::Diffuse { albedo } => {
                let rho = self.world.albedo(&albedo, &surf);
                self.direct_diffuse(&surf, ray, rho, sampler, stats)
            }
            Material::Mirror { tint, roughness } => {
                tint * self.reflected(
                    ray,
                    &surf,
                    roughness,
                    depth,
                    weight * tint,
                    medium,
                    sampler,
                    stats,
                )
            }
            Material::PartialSpecular {
                albedo,
                specularity,
                roughness,
                metallic_roughness,
            } => {
                let rho = self.world.albedo(&albedo, &surf);
                let (s, roughness) =
                    self.world
                        .specular(specularity, roughness, &metallic_roughness, &surf);
                let mirror = s * rho;
                let mut l = Rgb::BLACK;
                if s > 0.0 {
                    l += mirror
                        * self.reflected(
                            ray,
                            &surf,
                            roughness,
                            depth,
                            weight * mirror,
                            medium,
                            sampler,
                            stats,
                        );
                }
                if s < 1.0 {
                    l += (1.0 - s) * self.direct_diffuse(&surf, ray, rho, sampler, stats);
                }
                l
            }
            Material::Dielectric {
                ior,
                absorption,
                roughness,
            } => {
                let interface = Interface {
                    ior,
                    absorption,
                    roughness,
                };
                if roughness == 0.0 {
                    self.smooth_dielectric(
                        ray, &surf, &interface, depth, weight, medium, sampler, stats,
                    )
                } else {
                    self.rough_dielectric(
                        ray, &surf, &interface, depth, weight, medium, sampler, stats,
                    )
                }
            }
            Material::ThinDielectric {
                ior,
                tint,
                roughness,
            } => {
                let wall = straight::ThinWall {
                    ior,
                    tint,
                    roughness,
                };
                self.thin_dielectric(ray, &surf, &wall, depth, weight, medium, sampler, stats)
            }
        };
        if coverage < 1.0 {
            let emitted = if coverage == 0.0 { Rgb::BLACK } else { emitted };
            let l = self.behind(
                ray,
                &surf,
                emitted + l,
                coverage,
                depth,
                weight,
                medium,
                sampler,
                stats,
            );
            return transmittance * l;
        }
        transmittance * (emitted + l)
    }

    /// The MIS weight of the emission of the surface `surf` (hit `hit` of `ray`) found by a
    /// ray drawn from a glossy lobe: emissive triangles and emissive shapes are light-sampled.
    fn emitter_weight(
        &self,
        from: &Option<LobeSample>,
        hit: &Hit,
        surf: &SurfaceHit,
        ray: &Ray,
    ) -> f32 {
        let emitters = &self.world.emitters;
        let triangles = self.world.accel.triangle_count();
        self.lobe_weight(from, |l| {
            if hit.prim < triangles {
                emitters
                    .emissive_triangles()
                    .map_or(0.0, |t| t.pdf_hit(hit.prim, l.p, surf.p))
            } else {
                emitters
                    .shape_strategy((hit.prim - triangles) as usize)
                    .map_or(0.0, |s| emitters.pdf(s, l.p, l.n, ray.dir))
            }
        })
    }

    /// Direct light on a Lambertian surface (two-sided: lit on the side the ray came from):
    /// `Σ ρ/π · E · cosθ` over the point, spot and directional lights that the shadow rays find
    /// unblocked, plus for each emitter strategy one sample `ρ/π · L_e/pdf_ω · cosθ` with its
    /// shadow ray.
    fn direct_diffuse<S: Sampler>(
        &self,
        surf: &SurfaceHit,
        ray: &Ray,
        rho: Rgb,
        sampler: &mut S,
        stats: &mut TraceStats,
    ) -> Rgb {
        if rho.is_black() {
            return Rgb::BLACK;
        }
        let facing = surf.facing(ray.dir);
        let (ng, ns) = (facing * surf.ng, facing * surf.ns);
        let origin = surf.origin(ng);
        let mut e = Rgb::BLACK;
        for light in self.world.lights.iter().filter(|l| !l.is_area()) {
            let Some(ls) = crate::light::sample_light(light, surf.p) else {
                continue;
            };
            let light = LightPoint {
                wi: ls.wi,
                distance: ls.distance,
                on_surface: false,
            };
            e += self.lit(
                origin,
                surf,
                (ng, ns),
                &light,
                ls.irradiance,
                ray.time,
                stats,
            );
        }
        let emitters = &self.world.emitters;
        for strategy in 0..emitters.strategy_count() {
            let u = sampler.next_2d();
            let u_pick = sampler.next_1d();
            let Some(ls) = emitters.sample(strategy, surf.p, ns, u, u_pick, &self.world.textures)
            else {
                continue;
            };
            let light = LightPoint {
                wi: ls.wi,
                distance: ls.distance,
                on_surface: true,
            };
            e += self.lit(
                origin,
                surf,
                (ng, ns),
                &light,
                ls.radiance_over_pdf,
                ray.time,
                stats,
            );
        }
        rho * FRAC_1_PI * e
    }

    /// `V · value · cos θ` of the light point `light` at the surface `surf` whose normals
    /// `(ng, ns)` are turned to the lit side (`value` its irradiance, or radiance over pdf for
    /// a sampled emitter point; `V` its visibility through [`Cook::unoccluded`] from `origin`):
    /// black without a shadow ray when the light is behind either normal.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn lit(
        &self,
        origin: Vec3,
        surf: &SurfaceHit,
        (ng, ns): (Vec3, Vec3),
        light: &LightPoint,
        value: Rgb,
        time: f32,
        stats: &mut TraceStats,
    ) -> Rgb {
        let cos = ns.dot(light.wi);
        if cos <= 0.0 || ng.dot(light.wi) <= 0.0 {
            return Rgb::BLACK;
        }
        let v = self.unoccluded(origin, surf.p, light, time, stats);
        if v.is_black() {
            Rgb::BLACK
        } else {
            v * value * cos
        }
    }

    /// How much of the light point `light` is visible from `p` (shadow ray from the offset
    /// `origin`, at instant `time`; counted in `stats`): 0 or 1, or what surfaces that let
    /// light straight through pass ([`Cook::visibility`]). A point sampled on a surface is
    /// approached only to `1 − SHADOW_EPSILON` of its distance, since that surface (an
    /// emissive triangle or shape) is in the BVH; a point light's segment ends at the light.
    fn unoccluded(
        &self,
        origin: Vec3,
        p: Vec3,
        light: &LightPoint,
        time: f32,
        stats: &mut TraceStats,
    ) -> Rgb {
        stats.rays.shadow += 1;
        let shadow = if light.distance.is_finite() {
            let to = p + light.distance * light.wi - origin;
            let d = to.length();
            let reach = if light.on_surface {
                d * (1.0 - SHADOW_EPSILON)
            } else {
                d
            };
            Ray::segment(origin, to / d, reach)
        } else {
            Ray::new(origin, light.wi)
        };
        self.visibility(&shadow.at_time(time))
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

    /// Radiance reflected by a (glossy) mirror at `surf` toward `−ray.dir`, per unit tint:
    /// the perfect reflection for roughness 0; else the GGX lobe's direct light
    /// ([`Cook::glossy_direct`]) plus the reflection about a visible normal, times `G2/G1`.
    #[allow(clippy::too_many_arguments)]
    fn reflected<S: Sampler>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        roughness: f32,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        sampler: &mut S,
        stats: &mut TraceStats,
    ) -> Rgb {
        if !self.admit(depth, weight, stats) {
            return Rgb::BLACK;
        }
        let facing = surf.facing(ray.dir);
        let (ng, ns) = (facing * surf.ng, facing * surf.ns);
        if roughness == 0.0 {
            stats.rays.reflection += 1;
            let r = spawn(surf, reflect(ray.dir, ns), ray.time);
            return self.trace(&r, depth + 1, weight, medium, None, sampler, stats);
        }
        let frame = shading_frame(ns, ng, ray.dir);
        let ggx = Ggx::from_roughness(roughness);
        let wo = frame.to_local(-ray.dir);
        let direct = self.glossy_direct(surf, ray.time, &frame, ng, &ggx, wo, sampler, stats);
        let m = ggx.sample_visible_normal(wo, sampler.next_2d());
        let wi = reflect(-wo, m);
        let dir = frame.to_world(wi);
        if wi.z <= 0.0 || dir.dot(ng) <= 0.0 {
            // Below the macro surface: this single-scattering model absorbs it.
            return direct;
        }
        let lobe = ggx.g2(wo, wi) / ggx.g1(wo);
        let from = LobeSample {
            p: surf.p,
            n: frame.n,
            pdf: ggx.reflection_pdf(wo, wi),
        };
        stats.rays.reflection += 1;
        let r = spawn(surf, dir, ray.time);
        direct
            + lobe
                * self.trace(
                    &r,
                    depth + 1,
                    weight * lobe,
                    medium,
                    Some(from),
                    sampler,
                    stats,
                )
    }

    /// Direct light reflected by a GGX lobe (per unit tint; `ωo = wo` in `frame`): for point,
    /// spot and directional lights `D·G2/(4 cos θo) · E`, for each emitter strategy one light
    /// sample `D·G2/(4 cos θo) · L_e/pdf_ω` weighted by the power heuristic against the lobe's
    /// density `G1·D/(4 cos θo)`, each with its shadow ray.
    #[allow(clippy::too_many_arguments)]
    fn glossy_direct<S: Sampler>(
        &self,
        surf: &SurfaceHit,
        time: f32,
        frame: &Frame,
        ng: Vec3,
        ggx: &Ggx,
        wo: Vec3,
        sampler: &mut S,
        stats: &mut TraceStats,
    ) -> Rgb {
        let origin = surf.origin(ng);
        // f·cos θi for light arriving from unit local direction wi (microfacet BRDF with the
        // tint as its reflectance), and the lobe's density of wi.
        let lobe = |wi: Vec3| -> Option<(f32, f32)> {
            if wi.z <= 0.0 {
                return None;
            }
            let h = (wo + wi).normalize_or_zero();
            let f_cos = ggx.d(h) * ggx.g2(wo, wi) / (4.0 * wo.z);
            Some((f_cos, ggx.reflection_pdf(wo, wi)))
        };
        let visible = |wi: Vec3, distance: f32, on_surface: bool, stats: &mut TraceStats| {
            let light = LightPoint {
                wi,
                distance,
                on_surface,
            };
            self.unoccluded(origin, surf.p, &light, time, stats)
        };
        let mut l = Rgb::BLACK;
        for light in self.world.lights.iter().filter(|l| !l.is_area()) {
            let Some(ls) = crate::light::sample_light(light, surf.p) else {
                continue;
            };
            if ng.dot(ls.wi) <= 0.0 {
                continue;
            }
            let Some((f_cos, _)) = lobe(frame.to_local(ls.wi)) else {
                continue;
            };
            if f_cos > 0.0 {
                let v = visible(ls.wi, ls.distance, false, stats);
                if !v.is_black() {
                    l += f_cos * (v * ls.irradiance);
                }
            }
        }
        let emitters = &self.world.emitters;
        for strategy in 0..emitters.strategy_count() {
            let u = sampler.next_2d();
            let u_pick = sampler.next_1d();
            let Some(ls) =
                emitters.sample(strategy, surf.p, frame.n, u, u_pick, &self.world.textures)
            else {
                continue;
            };
            if ng.dot(ls.wi) <= 0.0 {
                continue;
            }
            let Some((f_cos, lobe_pdf)) = lobe(frame.to_local(ls.wi)) else {
                continue;
            };
            if f_cos > 0.0 {
                let v = visible(ls.wi, ls.distance, true, stats);
                if !v.is_black() {
                    let light_pdf = emitters.pdf(strategy, surf.p, frame.n, ls.wi);
                    l +=
                        (f_cos * power_heuristic(light_pdf, lobe_pdf)) * (v * ls.radiance_over_pdf);
                }
            }
        }
        l
    }

    /// A smooth dielectric interface, exactly the Whitted integrator's: Fresnel splits the
    /// ray into a reflected and a refracted one, both traced.
    #[allow(clippy::too_many_arguments)]
    fn smooth_dielectric<S: Sampler>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        interface: &Interface,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        sampler: &mut S,
        stats: &mut TraceStats,
    ) -> Rgb {
        let entering = ray.dir.dot(surf.ng) < 0.0;
        let n = if entering { surf.ns } else { -surf.ns };
        let eta = if entering {
            1.0 / interface.ior
        } else {
            interface.ior
        };
        let cos_i = (-ray.dir.dot(n)).clamp(0.0, 1.0);
        let fr = fresnel_dielectric(cos_i, eta);
        let ft = 1.0 - fr;
        let mut l = Rgb::BLACK;
        if fr > 0.0 && self.admit(depth, weight * fr, stats) {
            let r = spawn(surf, reflect(ray.dir, n), ray.time);
            stats.rays.reflection += 1;
            l += fr * self.trace(&r, depth + 1, weight * fr, medium, None, sampler, stats);
        }
        if ft > 0.0
            && self.admit(depth, weight * ft, stats)
            && let Some(dir) = refract(ray.dir, n, eta)
        {
            let t = spawn(surf, dir, ray.time);
            let inside = entering.then_some(interface.absorption);
            stats.rays.refraction += 1;
            l += ft * self.trace(&t, depth + 1, weight * ft, inside, None, sampler, stats);
        }
        l
    }

    /// A rough dielectric interface (Walter et al. 2007): a GGX visible normal `m` is drawn
    /// for `ωo`; the Fresnel reflectance of `m` is the probability of reflecting about it,
    /// else the ray refracts through it; either way the weight is `G2/G1`.
    #[allow(clippy::too_many_arguments)]
    fn rough_dielectric<S: Sampler>(
        &self,
        ray: &Ray,
        surf: &SurfaceHit,
        interface: &Interface,
        depth: u32,
        weight: Rgb,
        medium: Medium,
        sampler: &mut S,
        stats: &mut TraceStats,
    ) -> Rgb {
        let entering = ray.dir.dot(surf.ng) < 0.0;
        let (ng, ns) = if entering {
            (surf.ng, surf.ns)
        } else {
            (-surf.ng, -surf.ns)
        };
        let eta = if entering {
            1.0 / interface.ior
        } else {
            interface.ior
        };
        let Some(Microfacet {
            frame,
            ggx,
            wo,
            m,
            cos_om,
            u_choice,
        }) = draw_microfacet(ray.dir, ng, ns, interface.roughness, sampler)
        else {
            return Rgb::BLACK;
        };
        let fr = fresnel_dielectric(cos_om, eta);
        let (wi, kind) = if u_choice < fr {
            (reflect(-wo, m), RayKind::Reflection)
        } else {
            match refract(-wo, m, eta) {
                Some(t) => (t, RayKind::Refraction),
                None => (reflect(-wo, m), RayKind::Reflection),
            }
        };
        let reflection = kind == RayKind::Reflection;
        // A reflection must leave on the side it came from, a refraction on the other.
        if (wi.z > 0.0) != reflection || wi.z == 0.0 {
            return Rgb::BLACK;
        }
        let dir = frame.to_world(wi);
        if (dir.dot(ng) > 0.0) != reflection {
            return Rgb::BLACK;
        }
        let lobe = ggx.g2(wo, wi) / ggx.g1(wo);
        let weight = weight * lobe;
        if !self.admit(depth, weight, stats) {
            return Rgb::BLACK;
        }
        let next_medium = if reflection {
            medium
        } else {
            entering.then_some(interface.absorption)
        };
        if reflection {
            stats.rays.reflection += 1;
        } else {
            stats.rays.refraction += 1;
        }
        let r = spawn(surf, dir, ray.time);
        lobe * self.trace(&r, depth + 1, weight, next_medium, None, sampler, stats)
    }
}

/// Where a shadow ray goes: toward `wi`, `distance` away (infinite for directional lights and
/// the sky), onto a surface or to a point light.
struct LightPoint {
    wi: Vec3,
    distance: f32,
    on_surface: bool,
}

/// The parameters of a dielectric interface.
struct Interface {
    ior: f32,
    absorption: Rgb,
    roughness: f32,
}

/// The microfacet a rough interface scatters a ray from: the lobe's frame and distribution,
/// the outgoing direction `wo` and the drawn visible normal `m` in that frame with their cosine
/// (> 0), and the number that picks reflection or transmission.
pub(super) struct Microfacet {
    pub(super) frame: Frame,
    pub(super) ggx: Ggx,
    pub(super) wo: Vec3,
    pub(super) m: Vec3,
    pub(super) cos_om: f32,
    pub(super) u_choice: f32,
}

/// Draws, in this order, a GGX visible normal (2-D; Heitz 2018) of perceptual `roughness` seen
/// from the ray arriving along `dir` at a surface of normals `ng`, `ns` turned toward it, and
/// the reflect-or-transmit choice (1-D): the first dimensions of a rough dielectric or thin wall.
/// `None` when the drawn normal faces away from `wo` (the sample carries no light).
pub(super) fn draw_microfacet<S: Sampler>(
    dir: Vec3,
    ng: Vec3,
    ns: Vec3,
    roughness: f32,
    sampler: &mut S,
) -> Option<Microfacet> {
    let u = sampler.next_2d();
    let u_choice = sampler.next_1d();
    let frame = shading_frame(ns, ng, dir);
    let ggx = Ggx::from_roughness(roughness);
    let wo = frame.to_local(-dir);
    let m = ggx.sample_visible_normal(wo, u);
    let cos_om = wo.dot(m);
    (cos_om > 0.0).then_some(Microfacet {
        frame,
        ggx,
        wo,
        m,
        cos_om,
        u_choice,
    })
}

/// The local frame around the shading normal `ns` for a ray arriving along `dir` on the side
/// of `ng` (both turned toward the ray); where interpolated normals make `ns` face away from
/// the ray, the geometric normal is used instead, so that `ωo` is always above the frame.
#[inline]
fn shading_frame(ns: Vec3, ng: Vec3, dir: Vec3) -> Frame {
    if -dir.dot(ns) > 1e-6 {
        Frame::from_normal(ns)
    } else {
        Frame::from_normal(ng)
    }
}

/// A ray leaving `surf` in direction `dir` at instant `time`, its origin offset to the side
/// `dir` goes ([`SurfaceHit::origin`]).
#[inline]
fn spawn(surf: &SurfaceHit, dir: Vec3, time: f32) -> Ray {
    let n = if dir.dot(surf.ng) >= 0.0 {
        surf.ng
    } else {
        -surf.ng
    };
    Ray::new(surf.origin(n), dir).at_time(time)
}
