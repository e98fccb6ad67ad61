//! What a scene gets when its file has no camera or no lights, and the bounds of a scene.

use crate::scene::Scene;
use prism_core::{Light, ShapeGeometry, View};
use prism_math::{Aabb, Rgb, Vec3};

/// Vertical field of view of a generated camera: 40°.
pub const DEFAULT_FOV_Y_DEGREES: f32 = 40.0;

/// Irradiance of the default light, W/m²: π, so that a white Lambert surface facing it has
/// radiance 1.
pub const DEFAULT_LIGHT_IRRADIANCE: f32 = std::f32::consts::PI;

/// The world-space bounds of the scene's instanced meshes and bounded shapes (planes are
/// infinite and left out); `None` when there is nothing bounded.
pub fn scene_bounds(scene: &Scene) -> Option<Aabb> {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    let mut grow = |p: Vec3| {
        if p.is_finite() {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    };
    for inst in &scene.instances {
        let Some(mesh) = scene.meshes.get(inst.mesh as usize) else {
            continue;
        };
        for p in &mesh.positions {
            grow(inst.world_from_object.transform_point3(*p));
        }
    }
    for s in &scene.shapes {
        match s.geometry {
            ShapeGeometry::Sphere { center, radius }
            | ShapeGeometry::Disk { center, radius, .. } => {
                grow(center - Vec3::splat(radius));
                grow(center + Vec3::splat(radius));
            }
            ShapeGeometry::Box { min, max } => {
                grow(min);
                grow(max);
            }
            ShapeGeometry::Plane { .. } => {}
        }
    }
    (lo.cmple(hi).all()).then(|| Aabb::new(lo, hi))
}

/// A camera that sees all of `bounds` (or the origin's neighbourhood without bounds): it
/// looks at the centre from the +Z side, a little above (direction (0, 0.25, 1)), from
/// far enough that the bounding sphere fits the 40° vertical field of view.
pub fn framing_camera(bounds: Option<Aabb>) -> View {
    let (center, radius) = match bounds {
        Some(b) => {
            let c = 0.5 * (b.min + b.max);
            (c, (0.5 * (b.max - b.min).length()).max(1e-3))
        }
        None => (Vec3::ZERO, 1.0),
    };
    let fov = DEFAULT_FOV_Y_DEGREES.to_radians();
    let distance = radius / (0.5 * fov).sin() * 1.05;
    let dir = Vec3::new(0.0, 0.25, 1.0).normalize();
    View::look_at(center + distance * dir, center, Vec3::Y, fov).unwrap_or_else(|| {
        View::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, fov)
            .expect("a fixed valid camera")
    })
}

/// The default light of a scene without lights: a white directional light of irradiance
/// [`DEFAULT_LIGHT_IRRADIANCE`] that comes from over the camera's right shoulder — it
/// travels along the view direction turned 30° down and 20° to the left, so faces turned
/// to the camera are lit and shadows fall behind and below objects.
pub fn default_light(camera: &View) -> Light {
    let m = camera.world_from_camera;
    let right = m.x_axis.truncate().normalize_or_zero();
    let up = m.y_axis.truncate().normalize_or_zero();
    let forward = (-m.z_axis.truncate()).normalize_or_zero();
    let direction = (forward - 0.58 * up - 0.36 * right)
        .try_normalize()
        .unwrap_or(Vec3::NEG_Y);
    Light::Directional {
        direction,
        irradiance: Rgb::splat(DEFAULT_LIGHT_IRRADIANCE),
    }
}
