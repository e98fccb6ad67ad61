//! Light sources, in physically based units (see `docs/design.md`).

use prism_math::{Rgb, Vec3};

/// A light. Colour and strength are folded into one RGB quantity whose unit the variant names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// An isotropic point light of radiant intensity `intensity` (W/sr per channel):
    /// irradiance at distance `d`, angle θ to the normal, is `E = I·cosθ / d²`.
    Point {
        /// Where it is.
        position: Vec3,
        /// Radiant intensity, W/sr.
        intensity: Rgb,
    },
    /// Light from infinitely far away along `direction`, of irradiance `irradiance` (W/m²)
    /// on a surface perpendicular to it (glTF's directional light).
    Directional {
        /// Unit direction the light travels in (from the light to the scene).
        direction: Vec3,
        /// Irradiance on a perpendicular surface, W/m².
        irradiance: Rgb,
    },
    /// A point light restricted to a cone, with KHR_lights_punctual's falloff: with
    /// `t = clamp((cosθ − cos outer) / (cos inner − cos outer), 0, 1)`, the intensity is
    /// `intensity · t²`, θ measured from `direction`.
    Spot {
        /// Where it is.
        position: Vec3,
        /// Unit direction of the cone's axis (the way the light shines).
        direction: Vec3,
        /// Radiant intensity on the axis, W/sr.
        intensity: Rgb,
        /// Angle (radians) inside which the intensity is full; `0 ≤ inner < outer`.
        inner_cone: f32,
        /// Angle (radians) beyond which there is no light; `outer ≤ π/2`.
        outer_cone: f32,
    },
}

impl Light {
    /// The spot falloff factor `t²` of KHR_lights_punctual for `cos_theta` off the axis.
    pub fn spot_falloff(cos_theta: f32, inner_cone: f32, outer_cone: f32) -> f32 {
        let (cos_inner, cos_outer) = (inner_cone.cos(), outer_cone.cos());
        let t = if cos_inner > cos_outer {
            ((cos_theta - cos_outer) / (cos_inner - cos_outer)).clamp(0.0, 1.0)
        } else if cos_theta >= cos_outer {
            1.0
        } else {
            0.0
        };
        t * t
    }
}
