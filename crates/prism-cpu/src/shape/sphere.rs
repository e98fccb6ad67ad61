//! The sphere `|p − c| = r`.

use super::ShapeSurface;
use prism_math::{Ray, Vec2, Vec3};
use std::f32::consts::PI;

/// Nearest `t ∈ (0, t_max)` of the ray on the sphere. Uses the numerically careful form of
/// Haines et al., "Precision Improvements for Ray/Sphere Intersection", Ray Tracing Gems
/// ch. 7: the discriminant from the squared distance of the centre to the ray line (no
/// cancellation for distant spheres) and the two roots from `q` without subtracting near-equal
/// numbers.
#[inline]
pub fn intersect(center: Vec3, radius: f32, ray: &Ray) -> Option<f32> {
    let f = ray.origin - center;
    let a = ray.dir.length_squared();
    let b = f.dot(ray.dir); // half of the quadratic's b
    let l = f - (b / a) * ray.dir;
    let disc = radius * radius - l.length_squared();
    if disc < 0.0 {
        return None;
    }
    let c = f.length_squared() - radius * radius;
    let q = -b - b.signum() * (a * disc).sqrt();
    let (mut t0, mut t1) = (c / q, q / a);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    if t0 > 0.0 && t0 < ray.t_max {
        Some(t0)
    } else if t1 > 0.0 && t1 < ray.t_max {
        Some(t1)
    } else {
        None
    }
}

/// The surface at (approximate) hit point `p`: `p` is re-projected onto the sphere, which
/// removes most of the error of `origin + t·dir` (pbrt-v4, `Sphere::Intersect`), and the
/// normal is the outward radial direction; `uv` is left zero ([`uv`]).
#[inline]
pub fn surface(center: Vec3, radius: f32, p: Vec3) -> ShapeSurface {
    let n = (p - center).normalize();
    let p = center + radius * n;
    ShapeSurface {
        p,
        n,
        uv: Vec2::ZERO,
    }
}

/// Surface coordinates at the point of outward unit normal `n`: longitude and latitude about
/// +Y, in `[0,1]`.
#[inline]
pub fn uv(n: Vec3) -> Vec2 {
    let u = 0.5 + n.z.atan2(n.x) / (2.0 * PI);
    let v = n.y.clamp(-1.0, 1.0).acos() / PI;
    Vec2::new(u, v)
}
