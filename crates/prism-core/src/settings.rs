//! What a render call is asked to do.

/// Which light-transport algorithm a core runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Whitted 1980: direct light with shadow rays, perfect mirror and dielectric recursion.
    #[default]
    Whitted,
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
