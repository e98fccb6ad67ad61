//! What rays that escape the scene see: a constant or an equirectangular map (Blinn & Newell
//! 1976 reflection maps), with the direction ↔ texture-coordinate mapping of
//! [`prism_core::Environment::Map`].

use prism_core::{Environment, Texture};
use prism_math::{Rgb, Vec2, Vec3};
use std::f32::consts::{PI, TAU};

/// Texture coordinates of unit world direction `d`: `u = ½ + atan2(d.x, −d.z) / 2π`,
/// `v = acos(d.y) / π`.
#[inline]
pub fn direction_to_uv(d: Vec3) -> Vec2 {
    Vec2::new(
        0.5 + d.x.atan2(-d.z) / TAU,
        d.y.clamp(-1.0, 1.0).acos() / PI,
    )
}

/// The unit direction of texture coordinates `uv` (inverse of [`direction_to_uv`]).
#[inline]
pub fn uv_to_direction(uv: Vec2) -> Vec3 {
    let phi = (uv.x - 0.5) * TAU;
    let theta = uv.y * PI;
    let (sin_t, cos_t) = theta.sin_cos();
    Vec3::new(sin_t * phi.sin(), cos_t, -sin_t * phi.cos())
}

/// Radiance of `environment` seen along unit direction `d`.
#[inline]
pub fn radiance(environment: &Environment, textures: &[Texture], d: Vec3) -> Rgb {
    match *environment {
        Environment::Constant(l) => l,
        Environment::Map { texture, scale } => {
            let t = crate::texture::sample(&textures[texture as usize], direction_to_uv(d));
            scale * Rgb::new(t[0], t[1], t[2])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_round_trips_and_follows_the_convention() {
        assert!((direction_to_uv(Vec3::Y).y).abs() < 1e-6, "zenith is v = 0");
        assert!((direction_to_uv(Vec3::NEG_Z) - Vec2::new(0.5, 0.5)).length() < 1e-6);
        assert!((direction_to_uv(Vec3::X) - Vec2::new(0.75, 0.5)).length() < 1e-6);
        for uv in [
            Vec2::new(0.1, 0.3),
            Vec2::new(0.8, 0.9),
            Vec2::new(0.5, 0.02),
        ] {
            let back = direction_to_uv(uv_to_direction(uv));
            assert!((back - uv).length() < 1e-5, "{uv:?} → {back:?}");
        }
    }
}
