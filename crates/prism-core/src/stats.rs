//! What a render call did.

use serde::Serialize;

/// What a ray is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RayKind {
    /// A camera ray.
    Primary,
    /// A ray toward a light, answering only "is anything in the way?".
    Shadow,
    /// A mirror or Fresnel-reflection ray (including total internal reflection).
    Reflection,
    /// A ray transmitted through a dielectric interface.
    Refraction,
}

impl RayKind {
    /// The lower-case name (`primary`, `shadow`, `reflection`, `refraction`).
    pub fn name(self) -> &'static str {
        match self {
            RayKind::Primary => "primary",
            RayKind::Shadow => "shadow",
            RayKind::Reflection => "reflection",
            RayKind::Refraction => "refraction",
        }
    }
}

/// Rays traced, by what they were for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RayCounts {
    /// Camera rays.
    pub primary: u64,
    /// Rays toward a light, answering only "is anything in the way?".
    pub shadow: u64,
    /// Mirror and Fresnel-reflection rays (including total internal reflection).
    pub reflection: u64,
    /// Rays transmitted through a dielectric interface.
    pub refraction: u64,
}

impl RayCounts {
    /// All rays.
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflection + self.refraction
    }

    /// The count of one kind.
    pub fn of(&self, kind: RayKind) -> u64 {
        match kind {
            RayKind::Primary => self.primary,
            RayKind::Shadow => self.shadow,
            RayKind::Reflection => self.reflection,
            RayKind::Refraction => self.refraction,
        }
    }

    /// The sum of two counts, per kind.
    pub fn add(&self, o: &RayCounts) -> RayCounts {
        RayCounts {
            primary: self.primary + o.primary,
            shadow: self.shadow + o.shadow,
            reflection: self.reflection + o.reflection,
            refraction: self.refraction + o.refraction,
        }
    }
}

/// Statistics of the last [`crate::RenderCore::render`] call.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CoreStats {
    /// Rays traced, by kind.
    pub rays: RayCounts,
    /// The deepest recursion level reached (0 = primary rays only).
    pub max_depth_reached: u32,
    /// Secondary rays not traced because their weight fell below the threshold.
    pub rays_cut_by_weight: u64,
    /// Secondary rays not traced because the depth limit was reached.
    pub rays_cut_by_depth: u64,
    /// Wall-clock time of the call, seconds.
    pub render_seconds: f64,
    /// Threads the call ran on.
    pub threads: usize,
}
