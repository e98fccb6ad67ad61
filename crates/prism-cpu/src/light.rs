//! Direct light from the light sources: where each light is seen from a point and how much
//! it gives there.

use prism_core::Light;
use prism_math::{Rgb, Vec3};

/// A light as seen from a shading point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the shading point toward the light.
    pub wi: Vec3,
    /// Distance to the light (`f32::INFINITY` for a directional light).
    pub distance: f32,
    /// Irradiance on a surface facing the light, before the cosine: `I/d²` for point and spot
    /// lights (times the spot falloff), `E` for directional lights (W/m²).
    pub irradiance: Rgb,
}

/// How `light` illuminates point `p`, or `None` when it gives nothing there (outside a spot
/// cone, or at the light's own position, or behind a one-sided emitter).
///
/// Area lights are taken as point lights at their centre with their far-field intensity: a
/// sphere `I = π·r²·L` in every direction, a rectangle or disk of area `A` and normal `n`
/// `I(ω) = L·A·max(0, n·ω)` (a Lambertian emitter). That is the Whitted integrator's view of
/// them; the `cook` integrator samples their areas instead.
///
/// Always inlined: called, its `Option<LightSample>` came back through memory, stored as
/// scalars and loaded back as vectors (a store-forwarding stall on every shadow ray).
#[inline(always)]
pub fn sample_light(light: &Light, p: Vec3) -> Option<LightSample> {
    match *light {
        Light::Point {
            position,
            intensity,
        } => {
            let to = position - p;
            let d2 = to.length_squared();
            if d2 == 0.0 {
                return None;
            }
            let distance = d2.sqrt();
            Some(LightSample {
                wi: to / distance,
                distance,
                irradiance: intensity / d2,
            })
        }
        Light::Directional {
            direction,
            irradiance,
        } => Some(LightSample {
            wi: -direction,
            distance: f32::INFINITY,
            irradiance,
        }),
        Light::Spot {
            position,
            direction,
            intensity,
            inner_cone,
            outer_cone,
        } => {
            let to = position - p;
            let d2 = to.length_squared();
            if d2 == 0.0 {
                return None;
            }
            let distance = d2.sqrt();
            let wi = to / distance;
            let falloff = Light::spot_falloff((-wi).dot(direction), inner_cone, outer_cone);
            (falloff > 0.0).then(|| LightSample {
                wi,
                distance,
                irradiance: intensity * (falloff / d2),
            })
        }
        Light::Sphere {
            center,
            radius,
            radiance,
        } => {
            let to = center - p;
            let d2 = to.length_squared();
            if d2 <= radius * radius {
                return None;
            }
            let distance = d2.sqrt();
            Some(LightSample {
                wi: to / distance,
                distance,
                irradiance: radiance * (std::f32::consts::PI * radius * radius / d2),
            })
        }
        Light::Rect {
            corner,
            edge_u,
            edge_v,
            radiance,
        } => {
            let n = edge_u.cross(edge_v);
            let area = n.length();
            lambertian_emitter(
                corner + 0.5 * (edge_u + edge_v),
                n / area,
                area,
                radiance,
                p,
            )
        }
        Light::Disk {
            center,
            normal,
            radius,
            radiance,
        } => lambertian_emitter(
            center,
            normal,
            std::f32::consts::PI * radius * radius,
            radiance,
            p,
        ),
    }
}

/// A flat one-sided emitter of `area` and unit `normal` at `center` seen from `p` as a point
/// light of intensity `L·A·cos θ`.
#[inline]
pub(crate) fn lambertian_emitter(
    center: Vec3,
    normal: Vec3,
    area: f32,
    radiance: Rgb,
    p: Vec3,
) -> Option<LightSample> {
    let to = center - p;
    let d2 = to.length_squared();
    if d2 == 0.0 {
        return None;
    }
    let distance = d2.sqrt();
    let wi = to / distance;
    let cos_emit = -wi.dot(normal);
    (cos_emit > 0.0).then(|| LightSample {
        wi,
        distance,
        irradiance: radiance * (area * cos_emit / d2),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_falls_off_with_inverse_square() {
        let l = Light::Point {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Rgb::splat(8.0),
        };
        let s = sample_light(&l, Vec3::ZERO).unwrap();
        assert_eq!(s.wi, Vec3::Y);
        assert_eq!(s.distance, 2.0);
        assert_eq!(s.irradiance, Rgb::splat(2.0));
    }

    #[test]
    fn spot_light_follows_the_gltf_cone() {
        let (inner, outer) = (0.2f32, 0.4f32);
        let l = Light::Spot {
            position: Vec3::ZERO,
            direction: Vec3::NEG_Y,
            intensity: Rgb::splat(1.0),
            inner_cone: inner,
            outer_cone: outer,
        };
        let at = |angle: f32| {
            sample_light(&l, Vec3::new(angle.sin(), -angle.cos(), 0.0)).map(|s| s.irradiance.r)
        };
        assert_eq!(at(0.1), Some(1.0));
        assert_eq!(at(0.45), None);
        let mid = 0.3f32;
        let t = (mid.cos() - outer.cos()) / (inner.cos() - outer.cos());
        assert!((at(mid).unwrap() - t * t).abs() < 1e-6);
    }
}
