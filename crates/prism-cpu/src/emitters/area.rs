//! Sampling, densities and ray hits of the area lights (sphere, parallelogram, disk).
//!
//! A sphere is sampled uniformly over the cone of directions it subtends (Shirley, Wang &
//! Zimmerman, "Monte Carlo Techniques for Direct Lighting Calculations", TOG 1996; pbrt-v4
//! §6.2.4); flat lights uniformly over their area, the area density turned into a solid-angle
//! one by `pdf_ω = d² / (A·cos θ_l)` (pbrt-v4 §4.2.3).

use super::EmitterSample;
use crate::shape::{disk, plane, sphere};
use prism_core::Light;
use prism_math::sampling::concentric_disk;
use prism_math::{Frame, Ray, Rgb, Vec2, Vec3};
use std::f32::consts::{PI, TAU};

/// `1 − cos α_max` of the cone a sphere of radius `r` subtends from distance² `d2 > r²`,
/// written as `sin²α/(1 + cos α)` so that it does not cancel for small, distant spheres.
#[inline]
fn cone_one_minus_cos(r: f32, d2: f32) -> f32 {
    let sin2 = (r * r / d2).min(1.0);
    sin2 / (1.0 + (1.0 - sin2).sqrt())
}

/// The unit normal and area of a parallelogram light.
#[inline]
fn rect_frame(edge_u: Vec3, edge_v: Vec3) -> (Vec3, f32) {
    let n = edge_u.cross(edge_v);
    let area = n.length();
    (n / area, area)
}

/// One sample of area light `light` seen from `p` (None for a non-area light, from inside a
/// sphere, behind a flat light, or when the light emits nothing).
pub fn sample(light: &Light, p: Vec3, u: Vec2) -> Option<EmitterSample> {
    match *light {
        Light::Sphere {
            center,
            radius,
            radiance,
        } => {
            let to = center - p;
            let d2 = to.length_squared();
            if d2 <= radius * radius || radiance.is_black() {
                return None;
            }
            let d = d2.sqrt();
            let omc_max = cone_one_minus_cos(radius, d2);
            // cos θ uniform in [cos α_max, 1]: 1 − cos θ = u·(1 − cos α_max).
            let omc = u.x * omc_max;
            let cos_t = 1.0 - omc;
            let sin2_t = (omc * (2.0 - omc)).max(0.0);
            let phi = TAU * u.y;
            let sin_t = sin2_t.sqrt();
            let wi = Frame::from_normal(to / d)
                .to_world(Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t))
                .normalize();
            // Nearest root of |p + t·wi − c| = r: t = d cos θ − √(r² − d² sin² θ).
            let disc = (radius * radius - d2 * sin2_t).max(0.0);
            let distance = d * cos_t - disc.sqrt();
            Some(EmitterSample {
                wi,
                distance,
                radiance_over_pdf: radiance * (TAU * omc_max),
            })
        }
        Light::Rect {
            corner,
            edge_u,
            edge_v,
            radiance,
        } => {
            let (n, area) = rect_frame(edge_u, edge_v);
            flat_sample(corner + u.x * edge_u + u.y * edge_v, n, area, radiance, p)
        }
        Light::Disk {
            center,
            normal,
            radius,
            radiance,
        } => {
            let f = Frame::from_normal(normal);
            let d = radius * concentric_disk(u);
            let q = center + d.x * f.s + d.y * f.t;
            flat_sample(q, normal, PI * radius * radius, radiance, p)
        }
        _ => None,
    }
}

/// Point `q` of a one-sided flat emitter (unit normal `n`, area `area`) seen from `p`:
/// `L / pdf_ω = L·A·cos θ_l / d²`.
#[inline]
fn flat_sample(q: Vec3, n: Vec3, area: f32, radiance: Rgb, p: Vec3) -> Option<EmitterSample> {
    if radiance.is_black() {
        return None;
    }
    // The same quantity as the far-field intensity of a flat emitter seen from `p`.
    crate::light::lambertian_emitter(q, n, area, radiance, p).map(|ls| EmitterSample {
        wi: ls.wi,
        distance: ls.distance,
        radiance_over_pdf: ls.irradiance,
    })
}

/// The solid-angle density with which [`sample`] picks unit direction `wi` from `p` (0 where
/// it never does).
pub fn pdf(light: &Light, p: Vec3, wi: Vec3) -> f32 {
    match *light {
        Light::Sphere {
            center,
            radius,
            radiance,
        } => {
            let to = center - p;
            let d2 = to.length_squared();
            if d2 <= radius * radius || radiance.is_black() {
                return 0.0;
            }
            let omc_max = cone_one_minus_cos(radius, d2);
            // Inside the cone: 1 − cos θ ≤ 1 − cos α_max, compared without cancellation.
            let axis = to / d2.sqrt();
            let cos_t = wi.dot(axis);
            let sin2_t = wi.cross(axis).length_squared();
            if cos_t > 0.0 && sin2_t / (1.0 + cos_t) <= omc_max {
                1.0 / (TAU * omc_max)
            } else {
                0.0
            }
        }
        Light::Rect { radiance, .. } | Light::Disk { radiance, .. } => {
            if radiance.is_black() {
                return 0.0;
            }
            match hit(light, &Ray::new(p, wi)) {
                Some((t, n, area)) => {
                    let cos_l = -wi.dot(n);
                    if cos_l > 0.0 {
                        t * t / (area * cos_l)
                    } else {
                        0.0
                    }
                }
                None => 0.0,
            }
        }
        _ => 0.0,
    }
}

/// Where `ray` meets flat or spherical area light `light` in `(0, t_max)`: the distance along
/// the ray, the light's unit outward normal there and the light's area (for densities).
pub fn hit(light: &Light, ray: &Ray) -> Option<(f32, Vec3, f32)> {
    match *light {
        Light::Sphere { center, radius, .. } => {
            let t = sphere::intersect(center, radius, ray)?;
            let n = (ray.at(t) - center).normalize_or(Vec3::Y);
            Some((t, n, 2.0 * TAU * radius * radius))
        }
        Light::Rect {
            corner,
            edge_u,
            edge_v,
            ..
        } => {
            let (n, area) = rect_frame(edge_u, edge_v);
            let t = plane::intersect(corner, n, ray)?;
            // q − corner = s·edge_u + t·edge_v, solved with the cross products of the edges.
            let big_n = edge_u.cross(edge_v);
            let inv = 1.0 / big_n.length_squared();
            let d = ray.at(t) - corner;
            let s = d.cross(edge_v).dot(big_n) * inv;
            let r = edge_u.cross(d).dot(big_n) * inv;
            ((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&r)).then_some((t, n, area))
        }
        Light::Disk {
            center,
            normal,
            radius,
            ..
        } => {
            let t = disk::intersect(center, normal, radius, ray)?;
            Some((t, normal, PI * radius * radius))
        }
        _ => None,
    }
}

/// The radiance area light `light` sends back along `ray` where it meets it at `t` with outward
/// normal `n`: its radiance on the emitting side (outside a sphere, in front of a flat light),
/// black on the other.
pub fn radiance_toward(light: &Light, ray: &Ray, n: Vec3) -> Rgb {
    let l = match *light {
        Light::Sphere { radiance, .. }
        | Light::Rect { radiance, .. }
        | Light::Disk { radiance, .. } => radiance,
        _ => return Rgb::BLACK,
    };
    if ray.dir.dot(n) < 0.0 { l } else { Rgb::BLACK }
}
