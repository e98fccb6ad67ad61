//! Light-transport algorithms, and the statistics they keep.

pub mod cook;
pub mod debug;
pub mod explain;
pub mod recorder;
pub mod whitted;

use crate::world::World;
use prism_core::{IntegratorKind, RayCounts, RenderSettings};
use prism_math::{Ray, Rgb};

/// The integrator a render runs, as [`RenderSettings::integrator`] chooses.
pub enum Integrator<'a> {
    /// Whitted ray tracing.
    Whitted(whitted::Whitted<'a>),
    /// Distributed ray tracing; its camera rays come from [`crate::render::CookCamera`].
    Cook(cook::Cook<'a>),
    /// A debug view.
    Debug(debug::DebugView<'a>),
}

impl<'a> Integrator<'a> {
    /// The integrator `settings` asks for, over `world`.
    pub fn new(world: &'a World, settings: &RenderSettings) -> Self {
        match settings.integrator {
            IntegratorKind::Whitted => Integrator::Whitted(whitted::Whitted::new(world, settings)),
            IntegratorKind::Cook => Integrator::Cook(cook::Cook::new(world, settings)),
            kind => Integrator::Debug(debug::DebugView::new(world, settings, kind)),
        }
    }

    /// The value of one sample along camera ray `ray` for the integrators that draw no random
    /// numbers; the `cook` integrator is called with its sampler ([`cook::Cook::radiance`]),
    /// and here traces the ray through the pixel centre's sample 0.
    #[inline]
    pub fn radiance(&self, ray: &Ray, stats: &mut TraceStats) -> Rgb {
        match self {
            Integrator::Whitted(w) => w.radiance(ray, stats),
            Integrator::Cook(c) => {
                let mut sampler = crate::sampler::IndependentSampler::new(0, 0, 0);
                c.radiance(ray, &mut sampler, stats)
            }
            Integrator::Debug(d) => d.value(ray, stats),
        }
    }
}

/// What one thread traced; summed over tiles (integer sums, so the totals are deterministic).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraceStats {
    /// Rays by kind.
    pub rays: RayCounts,
    /// Deepest recursion level traced.
    pub max_depth_reached: u32,
    /// Secondary rays skipped because their weight fell below the threshold.
    pub cut_by_weight: u64,
    /// Secondary rays skipped at the depth limit.
    pub cut_by_depth: u64,
}

impl TraceStats {
    /// Both tallies together.
    pub fn merge(&self, o: &TraceStats) -> TraceStats {
        TraceStats {
            rays: self.rays.add(&o.rays),
            max_depth_reached: self.max_depth_reached.max(o.max_depth_reached),
            cut_by_weight: self.cut_by_weight + o.cut_by_weight,
            cut_by_depth: self.cut_by_depth + o.cut_by_depth,
        }
    }
}
