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
/// coordinates.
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
    let p = ray.at(t);
    match *shape {
        ShapeGeometry::Sphere { center, radius } => sphere::surface(center, radius, p),
        ShapeGeometry::Plane { point, normal } => plane::surface(point, normal, p),
        ShapeGeometry::Disk {
            center,
            normal,
            radius,
        } => disk::surface(center, normal, radius, p),
        ShapeGeometry::Box { min, max } => aabox::surface(min, max, p),
    }
}
