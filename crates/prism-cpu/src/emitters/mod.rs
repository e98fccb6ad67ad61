//! Everything that emits and is sampled by area or solid angle, for the integrators that
//! sample lights over their extent (`cook`): the area lights ([`Light::Sphere`],
//! [`Light::Rect`], [`Light::Disk`]), the emissive triangles (materials with non-black
//! emission) and the environment (constant or map).
//!
//! A diffuse point draws one sample from each *strategy* (one per area light, one per
//! emissive sphere or disk shape, one for all emissive triangles together, one for a
//! non-black environment); each sample carries
//! `L_e / pdf_ω`, so that `f · radiance_over_pdf · cos θ` (times the shadow ray's visibility)
//! is an unbiased estimate of that strategy's share of the reflected radiance.

mod area;
pub mod distribution;
mod sky;
mod triangles;

use prism_core::{Environment, Light, Shape, ShapeGeometry, Texture};
use prism_math::{Ray, Rgb, Vec2, Vec3};
pub use sky::Sky;
pub use triangles::{EmissiveTriangles, EmitterTriangle, mean_texel};

/// One light sample seen from a shading point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmitterSample {
    /// Unit direction from the point toward the sampled point.
    pub wi: Vec3,
    /// Distance to the sampled point (`f32::INFINITY` for the environment).
    pub distance: f32,
    /// Emitted radiance toward the point over the solid-angle density of `wi`:
    /// `L_e(q → p) / pdf_ω(wi)`.
    pub radiance_over_pdf: Rgb,
}

/// What a sampling strategy samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// The area light of this index in the world's light list.
    AreaLight(usize),
    /// The analytic shape of this index (a sphere or a disk) whose material emits.
    EmissiveShape(usize),
    /// All emissive triangles, one picked by power.
    EmissiveTriangles,
    /// The environment.
    Environment,
}

/// An area light surface hit by a ray (see [`Emitters::hit_light`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaLightHit {
    /// Distance along the ray.
    pub t: f32,
    /// Radiance sent back along the ray (black on the back of a flat light).
    pub radiance: Rgb,
    /// The strategy that samples this light (for [`Emitters::pdf`]).
    pub strategy: usize,
}

/// Everything that emits and is sampled by area or solid angle: the area lights, the emissive
/// triangles and the environment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Emitters {
    /// The area lights with their index in the world's light list.
    area_lights: Vec<(usize, Light)>,
    /// The emissive sphere and disk shapes, with their shape index, as the area light of the
    /// same surface and radiance (a disk emits from both sides: see [`facing`]).
    shapes: Vec<(usize, Light)>,
    triangles: Option<EmissiveTriangles>,
    sky: Option<Sky>,
}

impl Emitters {
    /// Built once per world from the lights (only the area lights are kept), the emitted
    /// radiance per material, the analytic shapes (the spheres and disks whose material
    /// emits are kept; emissive boxes and planes are seen by rays but not sampled), the
    /// world-space triangles of every instance with their emission and primitive id (only
    /// emissive ones are kept), and the environment with the textures it may name.
    pub fn build(
        lights: &[Light],
        emission: &[Rgb],
        shapes: &[Shape],
        triangles: impl IntoIterator<Item = EmitterTriangle>,
        environment: &Environment,
        textures: &[Texture],
    ) -> Self {
        let area_lights = lights
            .iter()
            .enumerate()
            .filter(|(_, l)| l.is_area())
            .map(|(i, l)| (i, *l))
            .collect();
        let shapes = shapes
            .iter()
            .enumerate()
            .filter_map(|(i, s)| {
                let radiance = *emission.get(s.material as usize)?;
                if radiance.is_black() {
                    return None;
                }
                let light = match s.geometry {
                    ShapeGeometry::Sphere { center, radius } => Light::Sphere {
                        center,
                        radius,
                        radiance,
                    },
                    ShapeGeometry::Disk {
                        center,
                        normal,
                        radius,
                    } => Light::Disk {
                        center,
                        normal,
                        radius,
                        radiance,
                    },
                    ShapeGeometry::Box { .. } | ShapeGeometry::Plane { .. } => return None,
                };
                Some((i, light))
            })
            .collect();
        let triangles = if emission.iter().all(|e| e.is_black()) {
            None
        } else {
            EmissiveTriangles::build(triangles)
        };
        Self {
            area_lights,
            shapes,
            triangles,
            sky: Sky::build(environment, textures),
        }
    }

    /// How many independent sampling strategies a diffuse point draws one sample from each:
    /// one per area light, one for all emissive triangles together (chosen by power), one for
    /// the environment when it is not black.
    pub fn strategy_count(&self) -> usize {
        self.area_lights.len()
            + self.shapes.len()
            + usize::from(self.triangles.is_some())
            + usize::from(self.sky.is_some())
    }

    /// What strategy `strategy` (`< strategy_count()`) samples: the area lights come first,
    /// in light order, then the emissive shapes in shape order, then the emissive triangles,
    /// then the environment.
    pub fn strategy(&self, strategy: usize) -> Strategy {
        let n = self.area_lights.len();
        let m = n + self.shapes.len();
        if strategy < n {
            Strategy::AreaLight(self.area_lights[strategy].0)
        } else if strategy < m {
            Strategy::EmissiveShape(self.shapes[strategy - n].0)
        } else if strategy == m && self.triangles.is_some() {
            Strategy::EmissiveTriangles
        } else {
            Strategy::Environment
        }
    }

    /// The strategy that samples analytic shape `shape`, if it is an emissive sphere or disk
    /// (for multiple importance sampling when a ray hits it: its primitive id minus the
    /// world's triangle count).
    pub fn shape_strategy(&self, shape: usize) -> Option<usize> {
        self.shapes
            .binary_search_by_key(&shape, |(i, _)| *i)
            .ok()
            .map(|k| self.area_lights.len() + k)
    }

    /// The emissive triangles, if any emits.
    pub fn emissive_triangles(&self) -> Option<&EmissiveTriangles> {
        self.triangles.as_ref()
    }

    /// The environment as a light, unless it is black.
    pub fn sky(&self) -> Option<&Sky> {
        self.sky.as_ref()
    }

    /// One sample of strategy `strategy` seen from point `p`, from uniform numbers `u` (2-D)
    /// and `u_pick` (1-D, picks the emissive triangle). `n` is the unit normal on the side
    /// being lit (facing the incoming ray), or zero when there is none: the constant
    /// environment is sampled cosine-weighted about it, so it must not point away from the
    /// hemisphere that reflects; the other strategies ignore it. `textures` are the world's
    /// (emissive triangles read their emissive textures there). `None` when the sample
    /// carries nothing (behind a flat light, inside a sphere light, a black texel…).
    pub fn sample(
        &self,
        strategy: usize,
        p: Vec3,
        n: Vec3,
        u: Vec2,
        u_pick: f32,
        textures: &[Texture],
    ) -> Option<EmitterSample> {
        match self.strategy(strategy) {
            Strategy::AreaLight(_) => area::sample(&self.area_lights[strategy].1, p, u),
            Strategy::EmissiveShape(_) => area::sample(&self.shape_light(strategy, p), p, u),
            Strategy::EmissiveTriangles => self.triangles.as_ref()?.sample(p, u, u_pick, textures),
            Strategy::Environment => self.sky.as_ref()?.sample(n, u),
        }
    }

    /// The solid-angle density with which [`Emitters::sample`] of `strategy` from `p` (normal
    /// `n` as there) picks unit direction `wi`, for multiple importance sampling. For the
    /// emissive triangles this sums over every triangle the half-line crosses (linear in
    /// their number); when a ray has hit a known emissive triangle use
    /// [`EmissiveTriangles::pdf_hit`] instead.
    pub fn pdf(&self, strategy: usize, p: Vec3, n: Vec3, wi: Vec3) -> f32 {
        match self.strategy(strategy) {
            Strategy::AreaLight(_) => area::pdf(&self.area_lights[strategy].1, p, wi),
            Strategy::EmissiveShape(_) => area::pdf(&self.shape_light(strategy, p), p, wi),
            Strategy::EmissiveTriangles => self.triangles.as_ref().map_or(0.0, |t| t.pdf(p, wi)),
            Strategy::Environment => self.sky.as_ref().map_or(0.0, |s| s.pdf(n, wi)),
        }
    }

    /// The emissive shape of strategy `strategy` as the area light `p` sees.
    #[inline]
    fn shape_light(&self, strategy: usize, p: Vec3) -> Light {
        facing(&self.shapes[strategy - self.area_lights.len()].1, p)
    }

    /// The closest area-light surface (sphere, rect, disk lights only — they are not in the
    /// BVH) hit by `ray` with `t < ray.t_max`, the radiance it sends back along the ray and
    /// its strategy.
    pub fn hit_light(&self, ray: &Ray) -> Option<AreaLightHit> {
        let mut best: Option<AreaLightHit> = None;
        let mut r = *ray;
        for (strategy, (_, light)) in self.area_lights.iter().enumerate() {
            if let Some((t, n, _)) = area::hit(light, &r) {
                r.t_max = t;
                best = Some(AreaLightHit {
                    t,
                    radiance: area::radiance_toward(light, ray, n),
                    strategy,
                });
            }
        }
        best
    }

    /// The closest area-light surface (sphere/rect/disk lights only — they are not in the
    /// BVH) hit by `ray` with `t < ray.t_max`: its `t` and the radiance it sends back along
    /// the ray.
    pub fn hit(&self, ray: &Ray) -> Option<(f32, Rgb)> {
        self.hit_light(ray).map(|h| (h.t, h.radiance))
    }
}

/// A two-sided emitter as the one-sided light that point `p` sees: a disk turned to face
/// `p` (from any point only one side of a flat surface is visible); a sphere unchanged (from
/// outside only its outer side is visible; from inside [`area::sample`] gives nothing).
#[inline]
fn facing(light: &Light, p: Vec3) -> Light {
    match *light {
        Light::Disk {
            center,
            normal,
            radius,
            radiance,
        } if (p - center).dot(normal) < 0.0 => Light::Disk {
            center,
            normal: -normal,
            radius,
            radiance,
        },
        l => l,
    }
}

#[cfg(test)]
mod tests;
