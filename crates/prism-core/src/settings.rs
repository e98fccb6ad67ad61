//! What a render call is asked to do.

/// Which light-transport algorithm a core runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Whitted 1980: direct light with shadow rays, perfect mirror and dielectric recursion.
    #[default]
    Whitted,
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
}

impl IntegratorKind {
    /// Every kind, in the order a viewer cycles through them.
    pub const ALL: [IntegratorKind; 10] = [
        IntegratorKind::Whitted,
        IntegratorKind::Normals,
        IntegratorKind::Albedo,
        IntegratorKind::Depth,
        IntegratorKind::Rays(None),
        IntegratorKind::Rays(Some(crate::RayKind::Primary)),
        IntegratorKind::Rays(Some(crate::RayKind::Shadow)),
        IntegratorKind::Rays(Some(crate::RayKind::Reflection)),
        IntegratorKind::Rays(Some(crate::RayKind::Refraction)),
        IntegratorKind::RecursionDepth,
    ];

    /// The name used on command lines and in overlays (`whitted`, `normals`, `rays-shadow`…).
    pub fn name(self) -> &'static str {
        use crate::RayKind as K;
        match self {
            IntegratorKind::Whitted => "whitted",
            IntegratorKind::Normals => "normals",
            IntegratorKind::Albedo => "albedo",
            IntegratorKind::Depth => "depth",
            IntegratorKind::Rays(None) => "rays",
            IntegratorKind::Rays(Some(K::Primary)) => "rays-primary",
            IntegratorKind::Rays(Some(K::Shadow)) => "rays-shadow",
            IntegratorKind::Rays(Some(K::Reflection)) => "rays-reflection",
            IntegratorKind::Rays(Some(K::Refraction)) => "rays-refraction",
            IntegratorKind::RecursionDepth => "recursion-depth",
        }
    }

    /// The kind called `name` (see [`IntegratorKind::name`]), if any.
    pub fn from_name(name: &str) -> Option<IntegratorKind> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// True for the debug views (everything but a light-transport algorithm).
    pub fn is_debug_view(self) -> bool {
        !matches!(self, IntegratorKind::Whitted)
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
        }
    }
}
