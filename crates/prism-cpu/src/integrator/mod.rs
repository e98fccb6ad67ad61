//! Light-transport algorithms, and the statistics they keep.

pub mod whitted;

use prism_core::RayCounts;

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
