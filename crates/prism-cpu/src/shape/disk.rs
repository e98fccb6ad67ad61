//! The disk `|p − c| ≤ r` in the plane through `c` with normal `n`.

use super::plane;
use prism_math::{Ray, Vec2, Vec3};

/// The plane hit, kept when it falls within the radius.
#[inline]
pub fn intersect(center: Vec3, normal: Vec3, radius: f32, ray: &Ray) -> Option<f32> {
    let t = plane::intersect(center, normal, ray)?;
    ((ray.at(t) - center).length_squared() <= radius * radius).then_some(t)
}

/// Surface coordinates of the disk point `p` (on its plane, as [`plane::surface`] puts it):
/// (radius fraction, angle fraction) in `[0,1]²`.
#[inline]
pub fn uv(center: Vec3, normal: Vec3, radius: f32, p: Vec3) -> Vec2 {
    let local = plane::uv(center, normal, p);
    let r = local.length() / radius;
    let phi = local.y.atan2(local.x) / std::f32::consts::TAU + 0.5;
    Vec2::new(r, phi)
}
