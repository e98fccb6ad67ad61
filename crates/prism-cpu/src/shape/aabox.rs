//! The axis-aligned box `[min, max]`, a closed solid.

use super::ShapeSurface;
use prism_math::{Ray, Vec2, Vec3};

/// Slab test (Kay & Kajiya 1986) without clamping at 0: the entry `t` when the box is ahead,
/// the exit `t` when the origin is inside, `None` when the box is behind or missed.
#[inline]
pub fn intersect(min: Vec3, max: Vec3, ray: &Ray) -> Option<f32> {
    let inv = ray.dir.recip();
    let ta = (min - ray.origin) * inv;
    let tb = (max - ray.origin) * inv;
    let t_near = ta.min(tb).max_element();
    let t_far = ta.max(tb).min_element();
    if t_near > t_far {
        return None;
    }
    if t_near > 0.0 && t_near < ray.t_max {
        Some(t_near)
    } else if t_near <= 0.0 && t_far > 0.0 && t_far < ray.t_max {
        Some(t_far)
    } else {
        None
    }
}

/// The surface at `p`: the face nearest to `p` gives the outward normal, and `p` is snapped
/// onto that face; `uv` is left zero ([`uv`]).
#[inline]
pub fn surface(min: Vec3, max: Vec3, p: Vec3) -> ShapeSurface {
    let size = (max - min).max(Vec3::splat(f32::MIN_POSITIVE));
    let mut best = (f32::INFINITY, 0usize, false);
    for axis in 0..3 {
        let to_min = (p[axis] - min[axis]).abs() / size[axis];
        let to_max = (p[axis] - max[axis]).abs() / size[axis];
        if to_min < best.0 {
            best = (to_min, axis, false);
        }
        if to_max < best.0 {
            best = (to_max, axis, true);
        }
    }
    let (_, axis, at_max) = best;
    let mut n = Vec3::ZERO;
    n[axis] = if at_max { 1.0 } else { -1.0 };
    let mut p = p;
    p[axis] = if at_max { max[axis] } else { min[axis] };
    ShapeSurface {
        p,
        n,
        uv: Vec2::ZERO,
    }
}

/// Surface coordinates of the point `p` on the face of outward normal `n` (as [`surface`]
/// gives them): the two other coordinates, normalised over the face.
#[inline]
pub fn uv(min: Vec3, max: Vec3, p: Vec3, n: Vec3) -> Vec2 {
    let size = (max - min).max(Vec3::splat(f32::MIN_POSITIVE));
    let axis = if n.x != 0.0 {
        0
    } else if n.y != 0.0 {
        1
    } else {
        2
    };
    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
    Vec2::new((p[a] - min[a]) / size[a], (p[b] - min[b]) / size[b])
}
