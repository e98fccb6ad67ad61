//! The Whitted integrator driven breadth first: a batch of camera rays is traced level by
//! level (all rays of depth `d` in one [`SceneAccel::closest_hits`] call, all their shadow
//! rays in one [`SceneAccel::any_hits`] call), so that the queries can run across rays.
//!
//! Each traced ray leaves a [`Node`]: the recipe of its radiance (the material's case, its
//! factors, the direct light summed over the lights in light order, the indices of its
//! children). Once the last level is traced the nodes are combined bottom-up with the very
//! expressions, in the very order, of the recursive [`Whitted::trace`] — floating-point
//! addition is not associative, so a path-throughput accumulation would not give its bits.
//! The pixels, and the [`TraceStats`], are those of the recursion bit for bit.
//!
//! What it shades itself: diffuse (textured or not), mirror, partially specular and smooth
//! dielectric surfaces (Beer absorption inside), misses, emission, the lights and the point
//! emitters. A ray that meets anything else (a thin-walled dielectric) is handed to the
//! recursive trace, whose answer becomes its node's value. Worlds whose shadow rays are not a
//! plain occlusion test, or that have BLEND coverage, are traced by the recursion throughout
//! ([`Whitted::breadth_first`]).
//!
//! [`SceneAccel::closest_hits`]: crate::accel::SceneAccel::closest_hits
//! [`SceneAccel::any_hits`]: crate::accel::SceneAccel::any_hits

use super::{Medium, Whitted, spawn};
use crate::accel::Hit;
use crate::integrator::TraceStats;
use crate::integrator::recorder::NoRecorder;
use crate::light::sample_light;
use crate::optics::{beer_transmittance, fresnel_dielectric, reflect, refract};
use crate::see_through::ShadowRule;
use crate::world::World;
use prism_core::{Material, RayKind};
use prism_math::{Ray, Rgb, Vec3};
use std::f32::consts::FRAC_1_PI;

/// No child: its radiance reads as black.
const NONE: u32 = u32::MAX;

/// How a node's radiance is made from its factors and its children's radiance (`L(c)`),
/// each as the recursive trace computes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Recipe {
    /// `a` as it is: a miss's environment radiance, or the recursive trace's answer.
    Value,
    /// Diffuse: `direct`.
    Diffuse,
    /// Mirror: `a · L(c0)` (`a` the tint).
    Mirror,
    /// Partially specular: from black, `+= a · L(c0)` (`a = s·ρ`) when `reflect`, then
    /// `+= b · direct` (`b = 1 − s`) when `direct`.
    Partial { reflect: bool, direct: bool },
    /// Smooth dielectric: `a · L(c0)` (`a = Fr`) when `reflect`, else black; then
    /// `+= b · L(c1)` (`b = Ft`) when `refract`.
    Dielectric { reflect: bool, refract: bool },
}

/// One traced ray's part of the radiance. Every recipe but [`Recipe::Value`] ends with
/// `e + l` when the world emits (`e` the surface's emission) and then `transmittance · l`.
#[derive(Clone, Copy, Debug)]
struct Node {
    recipe: Recipe,
    /// Beer transmittance of the medium over the ray's length (white in vacuum).
    transmittance: Rgb,
    a: Rgb,
    b: Rgb,
    /// The diffuse term `ρ/π · E` ([`Whitted::direct_diffuse`]).
    direct: Rgb,
    /// The emitted radiance of the surface hit.
    emitted: Rgb,
    /// The reflected and the transmitted child, or [`NONE`].
    children: [u32; 2],
}

impl Node {
    /// A node to be filled in when its ray is shaded.
    const PENDING: Node = Node {
        recipe: Recipe::Value,
        transmittance: Rgb::WHITE,
        a: Rgb::BLACK,
        b: Rgb::BLACK,
        direct: Rgb::BLACK,
        emitted: Rgb::BLACK,
        children: [NONE, NONE],
    };
}

/// What a ray of a level carries besides the ray: its node, its path weight (before its own
/// medium's transmittance), its medium and its kind.
#[derive(Clone, Copy, Debug)]
struct Traced {
    node: u32,
    weight: Rgb,
    medium: Medium,
    kind: RayKind,
}

/// A diffuse shading point waiting for its shadow rays: its node, `ρ`, the point, the
/// offset shadow-ray origin, the normals turned to the side lit, the ray's instant, and the
/// irradiance sums of the lights (`e`) and of the point emitters (`e_emitters`).
#[derive(Clone, Copy, Debug)]
struct DiffusePoint {
    node: u32,
    rho: Rgb,
    p: Vec3,
    origin: Vec3,
    ng: Vec3,
    ns: Vec3,
    time: f32,
    e: Rgb,
    e_emitters: Rgb,
}

/// A shadow ray's recipe: the diffuse point it serves, whether its source is a point emitter,
/// and the `E · cosθ` it adds when unblocked.
#[derive(Clone, Copy, Debug)]
struct ShadowTerm {
    point: u32,
    emitter: bool,
    irradiance_cos: Rgb,
}

/// One level's rays (structure of arrays: the rays for the query, the rest for shading).
#[derive(Default)]
struct Level {
    rays: Vec<Ray>,
    traced: Vec<Traced>,
}

impl Level {
    fn clear(&mut self) {
        self.rays.clear();
        self.traced.clear();
    }

    fn push(&mut self, ray: Ray, traced: Traced) {
        self.rays.push(ray);
        self.traced.push(traced);
    }
}

/// The buffers of the breadth-first trace, kept from batch to batch (one per worker), so
/// that a batch allocates nothing once they have grown to its size.
#[derive(Default)]
pub struct Wavefront {
    level: Level,
    /// The next level's reflected rays, then (appended before it is traced) its transmitted
    /// ones: each kind together, neighbours in the batch next to each other.
    reflected: Level,
    transmitted: Level,
    hits: Vec<Option<Hit>>,
    points: Vec<DiffusePoint>,
    shadow_rays: Vec<Ray>,
    shadow_terms: Vec<ShadowTerm>,
    blocked: Vec<bool>,
    nodes: Vec<Node>,
    radiance: Vec<Rgb>,
}

impl Wavefront {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// `out[i] = whitted.radiance(&rays[i], stats)` for every `i`, bit for bit, the stats
    /// counted alike; traced breadth first. `whitted` must be [`Whitted::breadth_first`].
    pub fn radiance(
        &mut self,
        whitted: &Whitted,
        rays: &[Ray],
        out: &mut [Rgb],
        stats: &mut TraceStats,
    ) {
        assert_eq!(rays.len(), out.len());
        debug_assert!(whitted.breadth_first());
        self.nodes.clear();
        self.level.clear();
        stats.rays.primary += rays.len() as u64;
        for ray in rays {
            let node = self.new_node();
            self.level.push(
                *ray,
                Traced {
                    node,
                    weight: Rgb::WHITE,
                    medium: None,
                    kind: RayKind::Primary,
                },
            );
        }
        let mut depth = 0;
        while !self.level.rays.is_empty() {
            self.trace_level(whitted, depth, stats);
            self.level.clear();
            std::mem::swap(&mut self.level, &mut self.reflected);
            self.level.rays.extend_from_slice(&self.transmitted.rays);
            self.level
                .traced
                .extend_from_slice(&self.transmitted.traced);
            self.transmitted.clear();
            depth += 1;
        }
        self.combine(!whitted.world.emission.is_empty());
        out.copy_from_slice(&self.radiance[..rays.len()]);
    }

    /// A pending node; its index.
    #[inline]
    fn new_node(&mut self) -> u32 {
        self.nodes.push(Node::PENDING);
        (self.nodes.len() - 1) as u32
    }

    /// Traces the rays of `self.level` (all at `depth`): their closest hits in one query, each
    /// shaded into its node (children into `self.reflected`, `self.transmitted`, diffuse
    /// points into `self.points`), then the shadow rays of the diffuse points.
    fn trace_level(&mut self, whitted: &Whitted, depth: u32, stats: &mut TraceStats) {
        let world = whitted.world;
        let n = self.level.rays.len();
        stats.max_depth_reached = stats.max_depth_reached.max(depth);
        self.hits.clear();
        self.hits.resize(n, None);
        world.accel.closest_hits(&self.level.rays, &mut self.hits);
        self.points.clear();
        for i in 0..n {
            let (ray, traced) = (self.level.rays[i], self.level.traced[i]);
            match self.hits[i] {
                None => {
                    self.nodes[traced.node as usize].a = world.escaped(ray.dir);
                }
                Some(hit) => self.shade(whitted, &ray, &hit, traced, depth, stats),
            }
        }
        self.shadow_rays(world, stats);
    }

    /// Shades the hit `hit` of `ray` (of `traced`, at `depth`) as [`Whitted::trace`] does,
    /// into its node: the children it admits are queued for the next level, a diffuse term's
    /// point for the shadow rays.
    fn shade(
        &mut self,
        whitted: &Whitted,
        ray: &Ray,
        hit: &Hit,
        traced: Traced,
        depth: u32,
        stats: &mut TraceStats,
    ) {
        let world = whitted.world;
        let medium = traced.medium;
        let transmittance = medium.map_or(Rgb::WHITE, |sigma| beer_transmittance(sigma, hit.t));
        let weight = traced.weight * transmittance;
        let surf = world.surface(ray, hit);
        let mut node = Node {
            transmittance,
            emitted: if world.emission.is_empty() {
                Rgb::BLACK
            } else {
                world.emitted(&surf)
            },
            ..Node::PENDING
        };
        match world.materials[surf.material as usize] {
            Material::Diffuse { albedo } => {
                let rho = world.albedo(&albedo, &surf);
                node.recipe = Recipe::Diffuse;
                self.diffuse_point(traced.node, ray, &surf, rho);
            }
            Material::Mirror { tint, .. } => {
                node.recipe = Recipe::Mirror;
                node.a = tint;
                let w = weight * tint;
                if whitted.admit(RayKind::Reflection, depth, w, stats, &mut NoRecorder) {
                    let facing = if ray.dir.dot(surf.ng) > 0.0 {
                        -1.0
                    } else {
                        1.0
                    };
                    let r = spawn(&surf, reflect(ray.dir, facing * surf.ns), ray.time);
                    stats.rays.reflection += 1;
                    node.children[0] = self.reflected_child(r, w, medium);
                }
            }
            Material::PartialSpecular {
                albedo,
                specularity,
                roughness,
                metallic_roughness,
            } => {
                let rho = world.albedo(&albedo, &surf);
                let (s, _) = world.specular(specularity, roughness, &metallic_roughness, &surf);
                let mirror = s * rho;
                node.recipe = Recipe::Partial {
                    reflect: s > 0.0,
                    direct: s < 1.0,
                };
                node.a = mirror;
                node.b = Rgb::splat(1.0 - s);
                if s > 0.0 {
                    let w = weight * mirror;
                    if whitted.admit(RayKind::Reflection, depth, w, stats, &mut NoRecorder) {
                        let facing = if ray.dir.dot(surf.ng) > 0.0 {
                            -1.0
                        } else {
                            1.0
                        };
                        let r = spawn(&surf, reflect(ray.dir, facing * surf.ns), ray.time);
                        stats.rays.reflection += 1;
                        node.children[0] = self.reflected_child(r, w, medium);
                    }
                }
                if s < 1.0 {
                    self.diffuse_point(traced.node, ray, &surf, rho);
                }
            }
            Material::Dielectric {
                ior, absorption, ..
            } => {
                let entering = ray.dir.dot(surf.ng) < 0.0;
                let n = if entering { surf.ns } else { -surf.ns };
                let eta = if entering { 1.0 / ior } else { ior };
                let cos_i = (-ray.dir.dot(n)).clamp(0.0, 1.0);
                let fr = fresnel_dielectric(cos_i, eta);
                let ft = 1.0 - fr;
                let (mut reflect_term, mut refract_term) = (false, false);
                if fr > 0.0
                    && whitted.admit(
                        RayKind::Reflection,
                        depth,
                        weight * fr,
                        stats,
                        &mut NoRecorder,
                    )
                {
                    let r = spawn(&surf, reflect(ray.dir, n), ray.time);
                    stats.rays.reflection += 1;
                    node.children[0] = self.reflected_child(r, weight * fr, medium);
                    reflect_term = true;
                }
                if ft > 0.0
                    && whitted.admit(
                        RayKind::Refraction,
                        depth,
                        weight * ft,
                        stats,
                        &mut NoRecorder,
                    )
                    && let Some(dir) = refract(ray.dir, n, eta)
                {
                    let t = spawn(&surf, dir, ray.time);
                    let inside = if entering { Some(absorption) } else { None };
                    stats.rays.refraction += 1;
                    let child = self.new_node();
                    self.transmitted.push(
                        t,
                        Traced {
                            node: child,
                            weight: weight * ft,
                            medium: inside,
                            kind: RayKind::Refraction,
                        },
                    );
                    node.children[1] = child;
                    refract_term = true;
                }
                node.recipe = Recipe::Dielectric {
                    reflect: reflect_term,
                    refract: refract_term,
                };
                node.a = Rgb::splat(fr);
                node.b = Rgb::splat(ft);
            }
            Material::ThinDielectric { .. } => {
                // Not shaded here: the recursion traces this ray (its hit again) and below.
                node = Node {
                    a: whitted.trace(
                        ray,
                        traced.kind,
                        depth,
                        traced.weight,
                        medium,
                        stats,
                        &mut NoRecorder,
                    ),
                    ..Node::PENDING
                };
            }
        }
        self.nodes[traced.node as usize] = node;
    }

    /// Queues the reflected ray `r` of path weight `weight` in `medium`; its node.
    #[inline]
    fn reflected_child(&mut self, r: Ray, weight: Rgb, medium: Medium) -> u32 {
        let node = self.new_node();
        self.reflected.push(
            r,
            Traced {
                node,
                weight,
                medium,
                kind: RayKind::Reflection,
            },
        );
        node
    }

    /// The diffuse term of node `node` ([`Whitted::direct_diffuse`]): black at once when `rho`
    /// is, else a point whose shadow rays the level traces. The surface is lit on the side
    /// `ray` came from.
    #[inline]
    fn diffuse_point(&mut self, node: u32, ray: &Ray, surf: &crate::world::SurfaceHit, rho: Rgb) {
        // The node's `direct` stays black (`Node::PENDING`) until the point's sum arrives.
        if rho.is_black() {
            return;
        }
        let facing = if ray.dir.dot(surf.ng) > 0.0 {
            -1.0
        } else {
            1.0
        };
        let (ng, ns) = (facing * surf.ng, facing * surf.ns);
        self.points.push(DiffusePoint {
            node,
            rho,
            p: surf.p,
            origin: surf.origin(ng),
            ng,
            ns,
            time: ray.time,
            e: Rgb::BLACK,
            e_emitters: Rgb::BLACK,
        });
    }

    /// The shadow rays of the level's diffuse points, light by light (each light's rays
    /// together), then the point emitters', in one occlusion query; each point's sums in
    /// light order, and its node's `ρ/π · E`.
    fn shadow_rays(&mut self, world: &World, stats: &mut TraceStats) {
        self.shadow_rays.clear();
        self.shadow_terms.clear();
        for light in &world.lights {
            for (i, pt) in self.points.iter().enumerate() {
                let Some(ls) = sample_light(light, pt.p) else {
                    continue;
                };
                let cos = pt.ns.dot(ls.wi);
                if cos <= 0.0 || pt.ng.dot(ls.wi) <= 0.0 {
                    continue;
                }
                stats.rays.shadow += 1;
                let shadow = if ls.distance.is_finite() {
                    let to = pt.p + ls.distance * ls.wi - pt.origin;
                    let d = to.length();
                    Ray::segment(pt.origin, to / d, d)
                } else {
                    Ray::new(pt.origin, ls.wi)
                };
                self.shadow_rays.push(shadow.at_time(pt.time));
                self.shadow_terms.push(ShadowTerm {
                    point: i as u32,
                    emitter: false,
                    irradiance_cos: ls.irradiance * cos,
                });
            }
        }
        for emitter in &world.point_emitters {
            for (i, pt) in self.points.iter().enumerate() {
                let Some(ls) = emitter.sample(pt.p) else {
                    continue;
                };
                let cos = pt.ns.dot(ls.wi);
                if cos <= 0.0 || pt.ng.dot(ls.wi) <= 0.0 {
                    continue;
                }
                stats.rays.shadow += 1;
                let to = emitter.shadow_target(pt.p) - pt.origin;
                let d = to.length();
                if d == 0.0 || to.dot(ls.wi) <= 0.0 {
                    continue;
                }
                self.shadow_rays
                    .push(Ray::segment(pt.origin, to / d, d).at_time(pt.time));
                self.shadow_terms.push(ShadowTerm {
                    point: i as u32,
                    emitter: true,
                    irradiance_cos: ls.irradiance * cos,
                });
            }
        }
        self.blocked.clear();
        self.blocked.resize(self.shadow_rays.len(), false);
        world.accel.any_hits(&self.shadow_rays, &mut self.blocked);
        for (term, blocked) in self.shadow_terms.iter().zip(&self.blocked) {
            if !blocked {
                let pt = &mut self.points[term.point as usize];
                if term.emitter {
                    pt.e_emitters += term.irradiance_cos;
                } else {
                    pt.e += term.irradiance_cos;
                }
            }
        }
        let emitters = !world.point_emitters.is_empty();
        for pt in &self.points {
            let mut e = pt.e;
            if emitters {
                e += pt.e_emitters;
            }
            self.nodes[pt.node as usize].direct = pt.rho * FRAC_1_PI * e;
        }
    }

    /// Every node's radiance from its children's (which come after it), last node first, with
    /// the expressions of [`Whitted::trace`]; `emits` whether the world has emission.
    fn combine(&mut self, emits: bool) {
        self.radiance.clear();
        self.radiance.resize(self.nodes.len(), Rgb::BLACK);
        for i in (0..self.nodes.len()).rev() {
            let node = &self.nodes[i];
            let child = |c: u32| {
                if c == NONE {
                    Rgb::BLACK
                } else {
                    self.radiance[c as usize]
                }
            };
            let l = match node.recipe {
                Recipe::Value => {
                    self.radiance[i] = node.a;
                    continue;
                }
                Recipe::Diffuse => node.direct,
                Recipe::Mirror => node.a * child(node.children[0]),
                Recipe::Partial { reflect, direct } => {
                    let mut l = Rgb::BLACK;
                    if reflect {
                        l += node.a * child(node.children[0]);
                    }
                    if direct {
                        l += node.b * node.direct;
                    }
                    l
                }
                Recipe::Dielectric { reflect, refract } => {
                    let mut l = if reflect {
                        node.a * child(node.children[0])
                    } else {
                        Rgb::BLACK
                    };
                    if refract {
                        l += node.b * child(node.children[1]);
                    }
                    l
                }
            };
            let l = if emits { node.emitted + l } else { l };
            self.radiance[i] = node.transmittance * l;
        }
    }
}

impl Whitted<'_> {
    /// Whether [`Wavefront::radiance`] can trace for this integrator: its shadow rays are the
    /// plain occlusion test and nothing is partially covering (decided once per world).
    pub fn breadth_first(&self) -> bool {
        self.shadows == ShadowRule::Opaque && self.world.blend.is_empty()
    }
}
