//! The ray tree behind one pixel (`prism explain`): recorded by [`TreeRecorder`] from the events
//! of the very Whitted code that renders, so its radiance *is* the rendered sample, and
//! [`RayNode::evaluate`] recomputes it from the recorded terms, in the renderer's order and
//! with its `f32` operations, bit for bit.

use super::TraceStats;
use super::recorder::{Cut, Recorder, Term};
use super::whitted::Whitted;
use crate::CpuCore;
use crate::accel::Hit;
use crate::camera::Camera;
use crate::light::LightSample;
use crate::render::camera_ray;
use crate::world::{SurfaceHit, World};
use prism_core::{CoreError, Material, RayKind, RenderSettings, ShapeGeometry};
use prism_math::{Ray, Rgb, Vec3};
use std::f32::consts::FRAC_1_PI;

/// One traced ray (primary, reflection or refraction) and what it brought back.
#[derive(Clone, Debug, PartialEq)]
pub struct RayNode {
    /// What the ray is for.
    pub kind: RayKind,
    /// Recursion level (0 = primary).
    pub depth: u32,
    /// Origin (already offset from the surface it leaves).
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// The product of every factor on the path to the pixel (before this ray's own Beer
    /// attenuation).
    pub weight: Rgb,
    /// σa of the dielectric the ray travels inside; `None` in vacuum.
    pub medium: Option<Rgb>,
    /// What it met.
    pub outcome: Outcome,
    /// The radiance it brought back, as the renderer computed it.
    pub radiance: Rgb,
}

/// What a ray met.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Nothing: it sees the environment's radiance.
    Miss {
        /// Environment radiance.
        environment: Rgb,
    },
    /// A surface.
    Hit(Box<HitNode>),
}

/// Which primitive was hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// A mesh triangle: primitive `prim`, triangle `triangle` of instance `instance`.
    Triangle {
        /// Primitive id in the core.
        prim: u32,
        /// Index of the instance.
        instance: usize,
        /// Triangle index within the instance's mesh.
        triangle: u32,
    },
    /// Analytic shape number `index` (the order of `set_shapes`).
    Shape {
        /// Index of the shape.
        index: usize,
        /// Its geometry.
        geometry: ShapeGeometry,
    },
}

/// A hit and how its radiance is made: `radiance = transmittance × Σ factor × term`.
#[derive(Clone, Debug, PartialEq)]
pub struct HitNode {
    /// Ray parameter (the distance) of the hit.
    pub t: f32,
    /// The primitive.
    pub surface: Surface,
    /// Hit point.
    pub point: Vec3,
    /// Unit geometric normal (outward / front side).
    pub ng: Vec3,
    /// Unit shading normal.
    pub ns: Vec3,
    /// Material index.
    pub material_index: u32,
    /// The material.
    pub material: Material,
    /// Beer's law over the way to the hit, when the ray travelled inside a dielectric.
    pub beer: Option<Beer>,
    /// `exp(−σa·t)`, or white in vacuum; multiplies everything the hit sends back.
    pub transmittance: Rgb,
    /// The Fresnel split, for dielectrics.
    pub dielectric: Option<DielectricSplit>,
    /// The terms of the radiance, in the order the renderer added them.
    pub terms: Vec<TermNode>,
    /// What the surface emits, added after the terms.
    pub emitted: Option<Rgb>,
    /// BLEND coverage `c` below 1: the hit sends back `c × (emitted + Σ terms) + (1 − c) ×
    /// L_behind`.
    pub coverage: Option<f32>,
    /// The ray that went on through a partially covering surface (factor `1 − c`).
    pub behind: Option<TermNode>,
}

/// Beer absorption along a segment inside a dielectric.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beer {
    /// Absorption coefficient σa per scene unit.
    pub sigma_a: Rgb,
    /// Distance travelled inside.
    pub distance: f32,
    /// `exp(−σa·distance)`.
    pub transmittance: Rgb,
}

/// How a dielectric interface split a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DielectricSplit {
    /// True when the ray enters the medium (arrives on the outer side).
    pub entering: bool,
    /// The material's index of refraction.
    pub ior: f32,
    /// Ratio of refractive indices `n_from / n_to` (`1/ior` entering, `ior` leaving).
    pub eta: f32,
    /// Cosine of the angle of incidence.
    pub cos_i: f32,
    /// Fresnel reflectance (1 at total internal reflection).
    pub fr: f32,
    /// Transmitted fraction `1 − Fr`.
    pub ft: f32,
}

/// One term of a hit's radiance.
#[derive(Clone, Debug, PartialEq)]
pub struct TermNode {
    /// The factor the renderer multiplied the term by (`tint`, `s·ρ`, `1 − s`, `Fr`, `Ft`, 1),
    /// or `None` for a cut ray that was never added.
    pub factor: Option<Rgb>,
    /// What is multiplied.
    pub source: TermSource,
}

/// What a term multiplies.
#[derive(Clone, Debug, PartialEq)]
pub enum TermSource {
    /// The radiance of a secondary ray.
    Ray(Box<RayNode>),
    /// A secondary ray not traced: black.
    Cut {
        /// What it would have been.
        kind: RayKind,
        /// Why it was not traced.
        reason: Cut,
        /// Its weight.
        weight: Rgb,
    },
    /// Direct diffuse light.
    Direct(DirectLight),
}

/// Direct diffuse light at a hit: `ρ/π · Σ_unblocked E·cosθ`.
#[derive(Clone, Debug, PartialEq)]
pub struct DirectLight {
    /// Reflectance ρ.
    pub rho: Rgb,
    /// Every light, in order.
    pub lights: Vec<LightContribution>,
    /// `ρ/π · E`, as the renderer computed it.
    pub radiance: Rgb,
}

/// What one light did at a diffuse hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightContribution {
    /// The light does not reach the point (outside a spot cone, or at the point itself).
    Unreached {
        /// Light index.
        light: usize,
    },
    /// The light is behind the surface (cosine ≤ 0 with the shading or geometric normal): no
    /// shadow ray.
    Behind {
        /// Light index.
        light: usize,
        /// N·L with the shading normal.
        cos: f32,
    },
    /// A shadow ray was traced.
    Shadow {
        /// Light index.
        light: usize,
        /// Shadow-ray origin (offset).
        origin: Vec3,
        /// Unit direction toward the light.
        dir: Vec3,
        /// Segment length (∞ for directional lights).
        t_max: f32,
        /// Distance to the light.
        distance: f32,
        /// Irradiance facing the light: `I/d²` (point, spot with falloff) or `E`.
        irradiance: Rgb,
        /// N·L with the shading normal.
        cos: f32,
        /// Whether geometry was in the way.
        blocked: bool,
    },
}

impl LightContribution {
    /// The light's index.
    pub fn light(&self) -> usize {
        match *self {
            LightContribution::Unreached { light }
            | LightContribution::Behind { light, .. }
            | LightContribution::Shadow { light, .. } => light,
        }
    }

    /// `N·L · I/d²` (irradiance times cosine) when the shadow ray was not blocked.
    pub fn term(&self) -> Option<Rgb> {
        match *self {
            LightContribution::Shadow {
                irradiance,
                cos,
                blocked: false,
                ..
            } => Some(irradiance * cos),
            _ => None,
        }
    }
}

impl DirectLight {
    /// `ρ/π · Σ E·cosθ` recomputed from the recorded lights, exactly as the renderer sums.
    pub fn evaluate(&self) -> Rgb {
        if self.rho.is_black() {
            return Rgb::BLACK;
        }
        let mut e = Rgb::BLACK;
        for l in &self.lights {
            if let Some(t) = l.term() {
                e += t;
            }
        }
        self.rho * FRAC_1_PI * e
    }
}

impl TermSource {
    /// The term's value recomputed from the tree.
    pub fn evaluate(&self) -> Rgb {
        match self {
            TermSource::Ray(node) => node.evaluate(),
            TermSource::Cut { .. } => Rgb::BLACK,
            TermSource::Direct(d) => d.evaluate(),
        }
    }
}

impl RayNode {
    /// The radiance recomputed from the leaves up, in the renderer's order and arithmetic: it
    /// equals [`RayNode::radiance`] bit for bit.
    pub fn evaluate(&self) -> Rgb {
        match &self.outcome {
            Outcome::Miss { environment } => *environment,
            Outcome::Hit(h) => {
                let mut l = Rgb::BLACK;
                for term in &h.terms {
                    if let Some(f) = term.factor {
                        l += f * term.source.evaluate();
                    }
                }
                if let Some(e) = h.emitted {
                    l = e + l;
                }
                if let Some(c) = h.coverage {
                    let behind = h
                        .behind
                        .as_ref()
                        .map_or(Rgb::BLACK, |t| t.source.evaluate());
                    l = c * l + (1.0 - c) * behind;
                }
                h.transmittance * l
            }
        }
    }

    /// Every node of the tree, depth first, this one first.
    pub fn walk(&self) -> Vec<&RayNode> {
        let mut out = vec![self];
        if let Outcome::Hit(h) = &self.outcome {
            for t in h.terms.iter().chain(&h.behind) {
                if let TermSource::Ray(child) = &t.source {
                    out.extend(child.walk());
                }
            }
        }
        out
    }

    /// The hit, if the ray hit something.
    pub fn hit(&self) -> Option<&HitNode> {
        match &self.outcome {
            Outcome::Hit(h) => Some(h),
            Outcome::Miss { .. } => None,
        }
    }
}

/// A ray under construction.
struct Open {
    node: RayNode,
    hit: Option<HitNode>,
    /// Finished children and cuts not yet claimed by a term.
    pending: Vec<TermSource>,
    direct: Option<DirectLight>,
    /// The next secondary term is the ray behind a partially covering surface.
    behind_next: bool,
}

/// Builds the [`RayNode`] tree from the Whitted integrator's events.
pub struct TreeRecorder<'a> {
    world: &'a World,
    stack: Vec<Open>,
    root: Option<RayNode>,
}

impl<'a> TreeRecorder<'a> {
    /// A recorder for rays traced in `world`.
    pub fn new(world: &'a World) -> Self {
        Self {
            world,
            stack: Vec::new(),
            root: None,
        }
    }

    /// The tree of the last primary ray traced.
    pub fn into_tree(self) -> Option<RayNode> {
        self.root
    }

    fn top(&mut self) -> &mut Open {
        self.stack.last_mut().expect("an event outside a ray")
    }
}

impl Recorder for TreeRecorder<'_> {
    fn ray(&mut self, kind: RayKind, ray: &Ray, depth: u32, weight: Rgb, medium: Option<Rgb>) {
        self.stack.push(Open {
            node: RayNode {
                kind,
                depth,
                origin: ray.origin,
                dir: ray.dir,
                weight,
                medium,
                outcome: Outcome::Miss {
                    environment: Rgb::BLACK,
                },
                radiance: Rgb::BLACK,
            },
            hit: None,
            pending: Vec::new(),
            direct: None,
            behind_next: false,
        });
    }

    fn miss(&mut self, radiance: Rgb) {
        self.top().node.outcome = Outcome::Miss {
            environment: radiance,
        };
    }

    fn hit(&mut self, hit: &Hit, surf: &SurfaceHit, transmittance: Rgb) {
        let world = self.world;
        let tri_count = world.accel.triangle_count();
        let surface = if hit.prim < tri_count {
            let (instance, triangle) = world.accel.locate_triangle(hit.prim);
            Surface::Triangle {
                prim: hit.prim,
                instance,
                triangle,
            }
        } else {
            let index = (hit.prim - tri_count) as usize;
            Surface::Shape {
                index,
                geometry: world.shapes[index].geometry,
            }
        };
        let open = self.top();
        let beer = open.node.medium.map(|sigma_a| Beer {
            sigma_a,
            distance: hit.t,
            transmittance,
        });
        open.hit = Some(HitNode {
            t: hit.t,
            surface,
            point: surf.p,
            ng: surf.ng,
            ns: surf.ns,
            material_index: surf.material,
            material: world.materials[surf.material as usize],
            beer,
            transmittance,
            dielectric: None,
            terms: Vec::new(),
            emitted: None,
            coverage: None,
            behind: None,
        });
    }

    fn direct(&mut self, rho: Rgb) {
        self.top().direct = Some(DirectLight {
            rho,
            lights: Vec::new(),
            radiance: Rgb::BLACK,
        });
    }

    fn light_skipped(&mut self, light: usize, sample: Option<(&LightSample, f32)>) {
        let c = match sample {
            None => LightContribution::Unreached { light },
            Some((_, cos)) => LightContribution::Behind { light, cos },
        };
        if let Some(d) = &mut self.top().direct {
            d.lights.push(c);
        }
    }

    fn shadow(&mut self, light: usize, ray: &Ray, sample: &LightSample, cos: f32, blocked: bool) {
        if let Some(d) = &mut self.top().direct {
            d.lights.push(LightContribution::Shadow {
                light,
                origin: ray.origin,
                dir: ray.dir,
                t_max: ray.t_max,
                distance: sample.distance,
                irradiance: sample.irradiance,
                cos,
                blocked,
            });
        }
    }

    fn direct_done(&mut self, radiance: Rgb) {
        if let Some(d) = &mut self.top().direct {
            d.radiance = radiance;
        }
    }

    fn dielectric(&mut self, entering: bool, ior: f32, eta: f32, cos_i: f32, fr: f32, ft: f32) {
        if let Some(h) = &mut self.top().hit {
            h.dielectric = Some(DielectricSplit {
                entering,
                ior,
                eta,
                cos_i,
                fr,
                ft,
            });
        }
    }

    fn cut(&mut self, kind: RayKind, reason: Cut, weight: Rgb) {
        self.top().pending.push(TermSource::Cut {
            kind,
            reason,
            weight,
        });
    }

    fn term(&mut self, factor: Rgb, term: Term) {
        let open = self.top();
        let source = match term {
            Term::Secondary => open.pending.pop().expect("a term without its ray"),
            Term::Direct => TermSource::Direct(open.direct.take().expect("a term without light")),
        };
        let behind = term == Term::Secondary && std::mem::take(&mut open.behind_next);
        if let Some(h) = &mut open.hit {
            let node = TermNode {
                factor: Some(factor),
                source,
            };
            if behind {
                h.behind = Some(node);
            } else {
                h.terms.push(node);
            }
        }
    }

    fn emitted(&mut self, radiance: Rgb) {
        if let Some(h) = &mut self.top().hit {
            h.emitted = Some(radiance);
        }
    }

    fn coverage(&mut self, coverage: f32) {
        let open = self.top();
        open.behind_next = true;
        if let Some(h) = &mut open.hit {
            h.coverage = Some(coverage);
        }
    }

    fn end(&mut self, radiance: Rgb) {
        let mut open = self.stack.pop().expect("end without a ray");
        open.node.radiance = radiance;
        if let Some(mut h) = open.hit {
            // Cut rays that no term claimed (a dielectric's unsplit branch) added nothing.
            h.terms
                .extend(open.pending.into_iter().map(|source| TermNode {
                    factor: None,
                    source,
                }));
            open.node.outcome = Outcome::Hit(Box::new(h));
        }
        match self.stack.last_mut() {
            Some(parent) => parent.pending.push(TermSource::Ray(Box::new(open.node))),
            None => self.root = Some(open.node),
        }
    }
}

/// The explanation of one sample of one pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Explanation {
    /// Pixel column.
    pub x: u32,
    /// Pixel row (0 at the top).
    pub y: u32,
    /// Sample index within the pixel.
    pub sample: u64,
    /// The ray tree, rooted at the camera ray.
    pub root: RayNode,
    /// The sample's radiance: what the renderer adds to the pixel.
    pub radiance: Rgb,
    /// What was traced.
    pub stats: TraceStats,
}

impl CpuCore {
    /// The Whitted ray tree of sample `sample` of pixel `(x, y)` of a `width × height` image
    /// rendered with `settings` (its jitter, seed and recursion limits; the integrator is
    /// always Whitted). With `settings.jitter` off and one sample, the radiance equals the
    /// rendered pixel bit for bit.
    #[allow(clippy::too_many_arguments)]
    pub fn explain_pixel(
        &mut self,
        settings: &RenderSettings,
        width: u32,
        height: u32,
        x: u32,
        y: u32,
        sample: u64,
    ) -> Result<Explanation, CoreError> {
        if x >= width || y >= height {
            return Err(CoreError::InvalidSettings(format!(
                "pixel ({x}, {y}) is outside the {width}×{height} image"
            )));
        }
        if width == 0 || height == 0 || width.max(height) > prism_core::MAX_IMAGE_SIDE {
            return Err(CoreError::InvalidSettings(format!(
                "image {width}×{height} is outside 1..={} pixels a side",
                prism_core::MAX_IMAGE_SIDE
            )));
        }
        crate::validate::settings(settings)?;
        let view = self
            .view
            .ok_or_else(|| CoreError::InvalidView("no camera was set".into()))?;
        let world = self.world()?;
        let camera = Camera::new(&view, width, height);
        let ray = camera_ray(
            &camera,
            settings,
            y as u64 * width as u64 + x as u64,
            x,
            y,
            sample,
        );
        let whitted = Whitted::new(world, settings);
        let mut rec = TreeRecorder::new(world);
        let mut stats = TraceStats::default();
        let radiance = whitted.radiance_recorded(&ray, &mut stats, &mut rec);
        let root = rec.into_tree().expect("a primary ray was traced");
        Ok(Explanation {
            x,
            y,
            sample,
            root,
            radiance,
            stats,
        })
    }
}
