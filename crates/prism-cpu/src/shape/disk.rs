//! The disk `|p − c| ≤ r` in the plane through `c` with normal `n`.

use super::{ShapeSurface, plane};
use prism_math::{Ray, Vec2, Vec3};

/// The plane hit, kept when it falls within the radius.
#[inline]
pub fn intersect(center: Vec3, normal: Vec3, radius: f32, ray: &Ray) -> Option<f32> {
    let t = plane::intersect(center, normal, ray)?;
    ((ray.at(t) - center).length_squared() <= radius * radius).then_some(t)
}

/// The surface at `p`; `uv` = (radius fraction, angle fraction) in `[0,1]²`.
pub fn surface(center: Vec3, normal: Vec3, radius: f32, p: Vec3) -> ShapeSurface {
    let s = plane::surface(center, normal, p);
    let r = s.uv.length() / radius;
    let phi = s.uv.y.atan2(s.uv.x) / std::f32::consts::TAU + 0.5;
    ShapeSurface {
        uv: Vec2::new(r, phi),
        ..s
    }
}
