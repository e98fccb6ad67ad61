//! Light sources, in physically based units (see `docs/design.md`).

use prism_math::{Mat3, Mat4, Rgb, Vec3};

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
    /// A sphere of uniform radiance `radiance` (W/(m²·sr)) leaving every point of its surface
    /// in every outward direction. Seen from far away it is a point light of intensity
    /// `π·r²·radiance`.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius, > 0.
        radius: f32,
        /// Emitted radiance, W/(m²·sr).
        radiance: Rgb,
    },
    /// A parallelogram `corner + s·edge_u + t·edge_v` (`s, t ∈ [0, 1]`) emitting `radiance`
    /// from its front side, the side `edge_u × edge_v` points to (a one-sided Lambertian
    /// emitter: a rectangular area light).
    Rect {
        /// One corner.
        corner: Vec3,
        /// First edge from `corner`.
        edge_u: Vec3,
        /// Second edge from `corner`, not parallel to `edge_u`.
        edge_v: Vec3,
        /// Emitted radiance, W/(m²·sr).
        radiance: Rgb,
    },
    /// A disk emitting `radiance` from its front side (the side `normal` points to).
    Disk {
        /// Centre.
        center: Vec3,
        /// Unit normal of the emitting side.
        normal: Vec3,
        /// Radius, > 0.
        radius: f32,
        /// Emitted radiance, W/(m²·sr).
        radiance: Rgb,
    },
}

impl Light {
    /// This light placed by `m` (positions transformed as points, directions by the linear
    /// part and renormalised, rectangle edges as vectors; a sphere's or disk's radius scales by
    /// the cube root of `|det|`, exact for uniform scales).
    pub fn transformed(&self, m: &Mat4) -> Light {
        let linear = Mat3::from_mat4(*m);
        let dir = |d: Vec3| (linear * d).normalize_or(d);
        let normal = |n: Vec3| (linear.inverse().transpose() * n).normalize_or(n);
        let radius_scale = linear.determinant().abs().cbrt();
        match *self {
            Light::Point {
                position,
                intensity,
            } => Light::Point {
                position: m.transform_point3(position),
                intensity,
            },
            Light::Directional {
                direction,
                irradiance,
            } => Light::Directional {
                direction: dir(direction),
                irradiance,
            },
            Light::Spot {
                position,
                direction,
                intensity,
                inner_cone,
                outer_cone,
            } => Light::Spot {
                position: m.transform_point3(position),
                direction: dir(direction),
                intensity,
                inner_cone,
                outer_cone,
            },
            Light::Sphere {
                center,
                radius,
                radiance,
            } => Light::Sphere {
                center: m.transform_point3(center),
                radius: radius * radius_scale,
                radiance,
            },
            Light::Rect {
                corner,
                edge_u,
                edge_v,
                radiance,
            } => Light::Rect {
                corner: m.transform_point3(corner),
                edge_u: linear * edge_u,
                edge_v: linear * edge_v,
                radiance,
            },
            Light::Disk {
                center,
                normal: n,
                radius,
                radiance,
            } => Light::Disk {
                center: m.transform_point3(center),
                normal: normal(n),
                radius: radius * radius_scale,
                radiance,
            },
        }
    }

    /// True for the lights with an area (sphere, rectangle, disk), which the `cook` integrator
    /// samples over their surface and which rays can see. The `whitted` integrator treats
    /// them as point lights at their centre of the same far-field intensity.
    pub fn is_area(&self) -> bool {
        matches!(
            self,
            Light::Sphere { .. } | Light::Rect { .. } | Light::Disk { .. }
        )
    }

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
