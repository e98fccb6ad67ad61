//! The infinite plane `(p − q)·n = 0`.

use super::ShapeSurface;
use prism_math::{Frame, Ray, Vec2, Vec3};

/// `t = (q − o)·n / (d·n)` (the lecture, slide 4), accepted in `(0, t_max)`; a ray parallel to
/// the plane misses.
#[inline]
pub fn intersect(point: Vec3, normal: Vec3, ray: &Ray) -> Option<f32> {
    let denom = ray.dir.dot(normal);
    if denom == 0.0 {
        return None;
    }
    let t = (point - ray.origin).dot(normal) / denom;
    (t > 0.0 && t < ray.t_max).then_some(t)
}

/// The surface at `p`, snapped back onto the plane; `uv` is left zero ([`uv`]).
#[inline]
pub fn surface(point: Vec3, normal: Vec3, p: Vec3) -> ShapeSurface {
    let p = p - (p - point).dot(normal) * normal;
    ShapeSurface {
        p,
        n: normal,
        uv: Vec2::ZERO,
    }
}

/// Surface coordinates of the plane point `p`: coordinates along the plane's tangent frame
/// ([`Frame::from_normal`]) from `point`.
#[inline]
pub fn uv(point: Vec3, normal: Vec3, p: Vec3) -> Vec2 {
    let local = Frame::from_normal(normal).to_local(p - point);
    Vec2::new(local.x, local.y)
}
