//! The analytic shapes: exact ray intersection (finding phase) and the surface at a hit
//! (shading phase), per shape in its own module.

pub mod aabox;
pub mod disk;
pub mod plane;
pub mod sphere;

use prism_core::ShapeGeometry;
use prism_math::{Ray, Vec2, Vec3};

/// The surface where a ray met a shape: the hit point (recomputed as accurately as the shape
/// allows, for robust ray spawning), the unit outward/front geometric normal and the surface
/// coordinates (zero when the caller did not ask for them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeSurface {
    /// The hit point.
    pub p: Vec3,
    /// Unit geometric normal of the shape's outside / front side.
    pub n: Vec3,
    /// Surface coordinates.
    pub uv: Vec2,
}

/// The nearest `t` in `(0, ray.t_max)` where `ray` meets `shape`.
#[inline]
pub fn intersect(shape: &ShapeGeometry, ray: &Ray) -> Option<f32> {
    match *shape {
        ShapeGeometry::Sphere { center, radius } => sphere::intersect(center, radius, ray),
        ShapeGeometry::Plane { point, normal } => plane::intersect(point, normal, ray),
        ShapeGeometry::Disk {
            center,
            normal,
            radius,
        } => disk::intersect(center, normal, radius, ray),
        ShapeGeometry::Box { min, max } => aabox::intersect(min, max, ray),
    }
}

/// The surface at parameter `t` of `ray`, which hit `shape` there.
#[inline]
pub fn surface(shape: &ShapeGeometry, ray: &Ray, t: f32) -> ShapeSurface {
    surface_with(shape, ray, t, true)
}

/// [`surface`], with the surface coordinates computed only when `with_uv` (they cost a
/// sphere two inverse trigonometric functions; `uv` is zero otherwise). The point and the
/// normal are the same either way. Always inlined into [`crate::world::World::surface`], for
/// the same reason as it.
#[inline(always)]
pub fn surface_with(shape: &ShapeGeometry, ray: &Ray, t: f32, with_uv: bool) -> ShapeSurface {
    let p = ray.at(t);
    let mut s = match *shape {
        ShapeGeometry::Sphere { center, radius } => sphere::surface(center, radius, p),
        ShapeGeometry::Plane { point, normal } => plane::surface(point, normal, p),
        ShapeGeometry::Disk { center, normal, .. } => plane::surface(center, normal, p),
        ShapeGeometry::Box { min, max } => aabox::surface(min, max, p),
    };
    if with_uv {
        s.uv = match *shape {
            ShapeGeometry::Sphere { .. } => sphere::uv(s.n),
            ShapeGeometry::Plane { point, normal } => plane::uv(point, normal, s.p),
            ShapeGeometry::Disk {
                center,
                normal,
                radius,
            } => disk::uv(center, normal, radius, s.p),
            ShapeGeometry::Box { min, max } => aabox::uv(min, max, s.p, s.n),
        };
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One shape of each kind and a ray that hits it.
    fn cases() -> Vec<(ShapeGeometry, Ray)> {
        let down = |x: f32, z: f32| Ray::new(Vec3::new(x, 5.0, z), Vec3::NEG_Y);
        vec![
            (
                ShapeGeometry::Sphere {
                    center: Vec3::new(0.2, 0.0, -0.1),
                    radius: 1.5,
                },
                down(0.7, 0.4),
            ),
            (
                ShapeGeometry::Plane {
                    point: Vec3::new(1.0, -1.0, 2.0),
                    normal: Vec3::Y,
                },
                down(0.3, -2.5),
            ),
            (
                ShapeGeometry::Disk {
                    center: Vec3::new(0.5, 0.0, 0.5),
                    normal: Vec3::Y,
                    radius: 2.0,
                },
                down(-0.4, 1.1),
            ),
            (
                ShapeGeometry::Box {
                    min: Vec3::new(-1.0, -2.0, -3.0),
                    max: Vec3::new(2.0, 1.0, 1.0),
                },
                down(0.5, -2.0),
            ),
        ]
    }

    #[test]
    fn uv_on_request_changes_nothing_else() {
        for (shape, ray) in cases() {
            let t = intersect(&shape, &ray).expect("the ray hits the shape");
            let (full, bare) = (
                surface(&shape, &ray, t),
                surface_with(&shape, &ray, t, false),
            );
            assert_eq!((full.p, full.n), (bare.p, bare.n), "{shape:?}");
            assert_eq!(bare.uv, Vec2::ZERO, "{shape:?}");
        }
    }

    #[test]
    fn uv_follow_each_shapes_mapping() {
        let uvs: Vec<Vec2> = cases()
            .into_iter()
            .map(|(shape, ray)| {
                let t = intersect(&shape, &ray).unwrap();
                surface(&shape, &ray, t).uv
            })
            .collect();
        // Sphere: n = (0.5, y, 0.5)/1.5 with y > 0: longitude atan2(z, x) = π/4, latitude
        // acos(y/r) from +Y.
        let n = Vec3::new(0.5, (1.5f32 * 1.5 - 0.5).sqrt(), 0.5) / 1.5;
        let expect = Vec2::new(0.625, n.y.acos() / std::f32::consts::PI);
        assert!((uvs[0] - expect).abs().max_element() < 1e-5, "{}", uvs[0]);
        // Plane: tangent-frame coordinates of the offset (−0.7, ·, −4.5), of length √20.74.
        assert!(
            (uvs[1].length() - 20.74f32.sqrt()).abs() < 1e-5,
            "{}",
            uvs[1]
        );
        // Disk: radius fraction |(−0.9, 0.6)| / 2; angle fraction in [0, 1].
        assert!((uvs[2].x - (0.81f32 + 0.36).sqrt() / 2.0).abs() < 1e-6);
        assert!((0.0..=1.0).contains(&uvs[2].y));
        // Box: the top face (+Y); the other coordinates z, x normalised: (1/4, 1/2).
        assert_eq!(uvs[3], Vec2::new(0.25, 0.5));
    }
}
