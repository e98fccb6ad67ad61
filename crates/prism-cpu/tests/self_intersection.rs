//! Rays spawned from a hit point never re-hit their own surface (pbrt's `Reintersect` test),
//! at any scale, for every primitive: the hit point is computed accurately and the origin is
//! offset by Wächter & Binder's method.

use prism_bvh::{WatertightRay, intersect_triangle};
use prism_core::ShapeGeometry;
use prism_cpu::shape;
use prism_math::{Ray, Vec3, offset_ray_origin, sampling::uniform_sphere};
use proptest::prelude::*;

fn dir(u: f32, v: f32) -> Vec3 {
    uniform_sphere(prism_math::Vec2::new(u, v))
}

/// A ray from outside aimed at the shape, its hit, and the surface there.
fn hit_from_outside(
    s: &ShapeGeometry,
    center: Vec3,
    scale: f32,
    du: f32,
    dv: f32,
) -> Option<shape::ShapeSurface> {
    let origin = center + 4.0 * scale * dir(du, dv);
    let aim = center + 0.3 * scale * dir(dv, du);
    let ray = Ray::new(origin, (aim - origin).normalize());
    let t = shape::intersect(s, &ray)?;
    Some(shape::surface(s, &ray, t))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn spawned_rays_leave_spheres_boxes_and_planes(
        cx in -1e4f32..1e4, cy in -1e4f32..1e4, cz in -1e3f32..1e3,
        scale_exp in -2.0f32..2.0,
        du in 0.0f32..1.0, dv in 0.0f32..1.0, eu in 0.0f32..1.0, ev in 0.0f32..1.0,
        kind in 0usize..4,
    ) {
        // Up to 10⁴ units from the origin and up to 10³ times the shape's size: the offset is
        // a few hundred ulps of |p|, so a shape much smaller than that (a 1 mm bead 100 km
        // away) would have no interior left to find.
        let scale = 10f32.powf(scale_exp);
        let center = (scale * Vec3::new(cx, cy, cz) / 10.0).clamp(Vec3::splat(-1e4), Vec3::splat(1e4));
        let normal = dir(dv, eu);
        let s = match kind {
            0 => ShapeGeometry::Sphere { center, radius: scale },
            1 => ShapeGeometry::Box { min: center - scale * Vec3::new(1.0, 0.5, 0.7), max: center + scale * Vec3::new(0.8, 1.0, 0.6) },
            2 => ShapeGeometry::Plane { point: center, normal },
            _ => ShapeGeometry::Disk { center, normal, radius: 2.0 * scale },
        };
        let Some(surf) = hit_from_outside(&s, center, scale, du, dv) else { return Ok(()) };
        // Any direction into the outer side of the surface: the spawned ray must not hit the
        // shape again (all these shapes are convex or flat).
        let mut d = dir(eu, ev);
        if d.dot(surf.n) < 0.0 { d = -d; }
        if d.dot(surf.n) < 1e-4 { return Ok(()) }
        let ray = Ray::new(offset_ray_origin(surf.p, surf.n), d);
        prop_assert!(shape::intersect(&s, &ray).is_none(), "re-hit {s:?} from {surf:?} toward {d:?}");
        // Into a solid: the spawned ray must find the far side, not its own starting point.
        if let ShapeGeometry::Sphere { radius, .. } = s {
            let d = -d;
            let cos = -d.dot(surf.n);
            if cos > 0.1 {
                let origin = offset_ray_origin(surf.p, -surf.n);
                let t = shape::intersect(&s, &Ray::new(origin, d));
                // The offset (a few hundred ulps of |p|) shortens the chord by about δ/cosθ.
                let tolerance = 2.0 * (origin - surf.p).length() / cos + 1e-3 * radius;
                let chord = 2.0 * radius * cos;
                prop_assert!(t.is_some_and(|t| (t - chord).abs() < tolerance), "chord {t:?} vs {chord}");
            }
        }
    }

    #[test]
    fn spawned_rays_leave_triangles(
        cx in -1e4f32..1e4, cy in -1e4f32..1e4, cz in -1e3f32..1e3,
        scale_exp in -2.0f32..2.0,
        a in 0.0f32..1.0, b in 0.0f32..1.0, c in 0.0f32..1.0, d0 in 0.0f32..1.0,
        b1 in 0.0f32..1.0, b2 in 0.0f32..1.0,
    ) {
        let center = Vec3::new(cx, cy, cz);
        let scale = 10f32.powf(scale_exp);
        let v = [center + scale * dir(a, b), center + scale * dir(b, c), center + scale * dir(c, d0)];
        let ng = (v[1] - v[0]).cross(v[2] - v[0]);
        prop_assume!(ng.length() > 1e-3 * scale * scale);
        let ng = ng.normalize();
        let (b1, b2) = if b1 + b2 > 1.0 { (1.0 - b1, 1.0 - b2) } else { (b1, b2) };
        let target = (1.0 - b1 - b2) * v[0] + b1 * v[1] + b2 * v[2];
        let origin = target + 3.0 * scale * dir(d0, a);
        let ray = Ray::new(origin, (target - origin).normalize());
        let Some(h) = intersect_triangle(&WatertightRay::new(&ray), f32::INFINITY, v[0], v[1], v[2]) else { return Ok(()) };
        let p = (1.0 - h.b1 - h.b2) * v[0] + h.b1 * v[1] + h.b2 * v[2];
        for side in [ng, -ng] {
            let mut d = dir(c, b1);
            if d.dot(side) < 0.0 { d = -d; }
            if d.dot(side) < 1e-4 { continue }
            let spawned = Ray::new(offset_ray_origin(p, side), d);
            prop_assert!(intersect_triangle(&WatertightRay::new(&spawned), f32::INFINITY, v[0], v[1], v[2]).is_none());
        }
    }
}
