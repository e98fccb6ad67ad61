//! What a render call is asked to do.

use prism_math::Vec2;

/// Which light-transport algorithm a core runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Whitted 1980: direct light with shadow rays, perfect mirror and dielectric recursion.
    #[default]
    Whitted,
    /// Cook, Porter & Carpenter 1984, distributed ray tracing: every integral of the Whitted
    /// model (pixel, lens, shutter, glossy lobes, light areas) sampled.
    Cook,
    /// Debug view: the shading normal at the first hit, raw components in `[−1, 1]` (world
    /// space, turned toward the camera); black on a miss.
    Normals,
    /// Debug view: the reflectance at the first hit (albedo; the tint of a mirror; white for a
    /// dielectric); black on a miss.
    Albedo,
    /// Debug view: the distance from the camera to the first hit in scene units, in all three
    /// channels; 0 on a miss.
    Depth,
    /// Debug view: rays of the Whitted tree per sample — of one kind, or of every kind when
    /// `None` — in all three channels.
    Rays(Option<crate::RayKind>),
    /// Debug view: the deepest recursion level of the Whitted tree per sample (0 = the primary
    /// ray only), in all three channels.
    RecursionDepth,
    /// Debug view: BVH nodes visited plus primitives tested by the primary ray, in all three
    /// channels.
    BvhCost,
}

impl IntegratorKind {
    /// Every kind, in the order a viewer cycles through them.
    pub const ALL: [IntegratorKind; 12] = [
        IntegratorKind::Whitted,
        IntegratorKind::Cook,
        IntegratorKind::Normals,
        IntegratorKind::Albedo,
        IntegratorKind::Depth,
        IntegratorKind::Rays(None),
        IntegratorKind::Rays(Some(crate::RayKind::Primary)),
        IntegratorKind::Rays(Some(crate::RayKind::Shadow)),
        IntegratorKind::Rays(Some(crate::RayKind::Reflection)),
        IntegratorKind::Rays(Some(crate::RayKind::Refraction)),
        IntegratorKind::RecursionDepth,
        IntegratorKind::BvhCost,
    ];

    /// The name used on command lines and in overlays (`whitted`, `normals`, `rays-shadow`…).
    pub fn name(self) -> &'static str {
        use crate::RayKind as K;
        match self {
            IntegratorKind::Whitted => "whitted",
            IntegratorKind::Cook => "cook",
            IntegratorKind::Normals => "normals",
            IntegratorKind::Albedo => "albedo",
            IntegratorKind::Depth => "depth",
            IntegratorKind::Rays(None) => "rays",
            IntegratorKind::Rays(Some(K::Primary)) => "rays-primary",
            IntegratorKind::Rays(Some(K::Shadow)) => "rays-shadow",
            IntegratorKind::Rays(Some(K::Reflection)) => "rays-reflection",
            IntegratorKind::Rays(Some(K::Refraction)) => "rays-refraction",
            IntegratorKind::RecursionDepth => "recursion-depth",
            IntegratorKind::BvhCost => "bvh-cost",
        }
    }

    /// The kind called `name` (see [`IntegratorKind::name`]), if any.
    pub fn from_name(name: &str) -> Option<IntegratorKind> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// True for the debug views (everything but a light-transport algorithm).
    pub fn is_debug_view(self) -> bool {
        !matches!(self, IntegratorKind::Whitted | IntegratorKind::Cook)
    }
}

/// A separable pixel filter with its support radius in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelFilter {
    /// Constant over `[−r, r]` (r = 0.5 is the plain box filter of the pixel).
    Box {
        /// Radius, pixels.
        radius: f32,
    },
    /// `max(0, r − |x|)`.
    Tent {
        /// Radius, pixels.
        radius: f32,
    },
    /// `exp(−x²/(2σ²)) − exp(−r²/(2σ²))`, σ = r/3 (pbrt's truncated Gaussian).
    Gaussian {
        /// Radius, pixels.
        radius: f32,
    },
    /// Mitchell & Netravali (SIGGRAPH 1988) cubic with B = C = 1/3, scaled to `[−r, r]`.
    Mitchell {
        /// Radius, pixels.
        radius: f32,
    },
    /// The 4-term Blackman–Harris window (Harris, Proc. IEEE 1978) over `[−r, r]`.
    BlackmanHarris {
        /// Radius, pixels.
        radius: f32,
    },
}

impl PixelFilter {
    /// The filter's support radius in pixels.
    pub fn radius(&self) -> f32 {
        match *self {
            PixelFilter::Box { radius }
            | PixelFilter::Tent { radius }
            | PixelFilter::Gaussian { radius }
            | PixelFilter::Mitchell { radius }
            | PixelFilter::BlackmanHarris { radius } => radius,
        }
    }

    /// The 1-D profile `f₁(x)`, zero outside `[−r, r]`.
    pub fn eval_1d(&self, x: f32) -> f32 {
        let r = self.radius();
        let ax = x.abs();
        if ax > r {
            return 0.0;
        }
        match self {
            PixelFilter::Box { .. } => 1.0,
            PixelFilter::Tent { .. } => r - ax,
            PixelFilter::Gaussian { .. } => {
                let sigma = r / 3.0;
                let g = |v: f32| (-v * v / (2.0 * sigma * sigma)).exp();
                (g(ax) - g(r)).max(0.0)
            }
            PixelFilter::Mitchell { .. } => mitchell_1d(2.0 * ax / r, 1.0 / 3.0, 1.0 / 3.0),
            PixelFilter::BlackmanHarris { .. } => {
                // w(t) over t ∈ [0, 1] with the window's centre at t = 1/2.
                let t = 0.5 + 0.5 * x / r;
                let tau = std::f32::consts::TAU;
                0.35875 - 0.48829 * (tau * t).cos() + 0.14128 * (2.0 * tau * t).cos()
                    - 0.01168 * (3.0 * tau * t).cos()
            }
        }
    }

    /// `f(x, y) = f₁(x)·f₁(y)`.
    pub fn eval(&self, offset: Vec2) -> f32 {
        self.eval_1d(offset.x) * self.eval_1d(offset.y)
    }
}

/// The Mitchell–Netravali cubic at `|x| ∈ [0, 2]` (its natural support).
fn mitchell_1d(x: f32, b: f32, c: f32) -> f32 {
    let x = x.abs();
    let v = if x < 1.0 {
        (12.0 - 9.0 * b - 6.0 * c) * x * x * x
            + (-18.0 + 12.0 * b + 6.0 * c) * x * x
            + (6.0 - 2.0 * b)
    } else if x < 2.0 {
        (-b - 6.0 * c) * x * x * x
            + (6.0 * b + 30.0 * c) * x * x
            + (-12.0 * b - 48.0 * c) * x
            + (8.0 * b + 24.0 * c)
    } else {
        0.0
    };
    v / 6.0
}

impl PixelFilter {
    /// Every filter's name on command lines, with its default radius in pixels.
    pub const NAMES: [(&'static str, f32); 5] = [
        ("box", 0.5),
        ("tent", 1.0),
        ("gaussian", 1.5),
        ("mitchell", 2.0),
        ("blackman-harris", 2.0),
    ];

    /// The filter called `name` with `radius` (see [`PixelFilter::NAMES`]).
    pub fn from_name(name: &str, radius: f32) -> Option<PixelFilter> {
        Some(match name {
            "box" => PixelFilter::Box { radius },
            "tent" => PixelFilter::Tent { radius },
            "gaussian" => PixelFilter::Gaussian { radius },
            "mitchell" => PixelFilter::Mitchell { radius },
            "blackman-harris" => PixelFilter::BlackmanHarris { radius },
            _ => return None,
        })
    }

    /// The name of the filter's kind (`"box"`, `"tent"`…).
    pub fn name(&self) -> &'static str {
        match self {
            PixelFilter::Box { .. } => "box",
            PixelFilter::Tent { .. } => "tent",
            PixelFilter::Gaussian { .. } => "gaussian",
            PixelFilter::Mitchell { .. } => "mitchell",
            PixelFilter::BlackmanHarris { .. } => "blackman-harris",
        }
    }
}

impl Default for PixelFilter {
    /// Blackman–Harris of radius 2 px: smooth, nearly free of ringing.
    fn default() -> Self {
        PixelFilter::BlackmanHarris { radius: 2.0 }
    }
}

/// Which sequence the `cook` integrator draws its samples from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SampleSequence {
    /// Owen-scrambled Sobol points (Burley 2020), stratified per dimension pair.
    #[default]
    Sobol,
    /// Independent uniform random numbers (PCG), for comparison.
    Independent,
}

/// What a shadow ray does where it meets a solid dielectric (glass, water: a surface that
/// bends the rays it passes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GlassShadows {
    /// It is blocked: Whitted's rule, and that of the `shared/refs` scenes. Light reaching a
    /// surface through curved glass is a caustic, which neither integrator traces.
    #[default]
    Block,
    /// It goes on in a straight line, passing `1 − F` at every interface it crosses (the
    /// exact Fresnel reflectance at the angle it meets the surface, seen from outside) and
    /// Beer's `exp(−σa·d)` over the chord `d` inside: the "transparent shadow" approximation.
    /// Right for a pane or a cube (parallel faces leave a ray's direction as it was), an
    /// approximation for curved glass (it ignores the focusing into caustics).
    Transmit,
}

impl GlassShadows {
    /// The name on command lines: `block` or `transmit`.
    pub fn name(self) -> &'static str {
        match self {
            GlassShadows::Block => "block",
            GlassShadows::Transmit => "transmit",
        }
    }
}

/// Parameters of one [`crate::RenderCore::render`] call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Samples per pixel this call adds to the frame buffer, ≥ 1.
    pub spp: u32,
    /// Whether camera rays are jittered uniformly over the pixel (a box filter). Without
    /// jitter every sample goes through the pixel centre.
    pub jitter: bool,
    /// Longest chain of reflection/refraction rays after the primary ray (0 = primary only).
    pub max_depth: u32,
    /// A ray whose weight (the product of the reflectances along its path, largest channel)
    /// falls below this is not traced (lecture question 5).
    pub min_weight: f32,
    /// Seed of every random number; the image depends on it, never on the thread count.
    pub seed: u64,
    /// Worker threads; 0 means one per available core.
    pub threads: usize,
    /// The light-transport algorithm.
    pub integrator: IntegratorKind,
    /// The pixel reconstruction filter of the `cook` integrator.
    pub filter: PixelFilter,
    /// The sample sequence of the `cook` integrator.
    pub sequence: SampleSequence,
    /// Whether shadow rays pass through solid dielectrics (both integrators).
    pub glass_shadows: GlassShadows,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            spp: 1,
            jitter: false,
            max_depth: 8,
            min_weight: 1e-3,
            seed: 0,
            threads: 0,
            integrator: IntegratorKind::Whitted,
            filter: PixelFilter::default(),
            sequence: SampleSequence::default(),
            glass_shadows: GlassShadows::default(),
        }
    }
}
