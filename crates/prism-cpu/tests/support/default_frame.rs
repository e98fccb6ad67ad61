//! The default scene's acceleration structure and one frame of its rays, for the batched
//! queries' test (`tests/batch_query.rs`) and measurement (`examples/batch_queries.rs`).

use prism_cpu::accel::{MeshAccel, SceneAccel};
use prism_cpu::camera::Camera;
use prism_math::{Ray, Vec2, Vec3, offset_ray_origin};
use std::sync::Arc;

/// The built-in default scene (`scenes/whitted-classic.toml`) as the CPU core builds its
/// top level: the meshes in world space, the instances and shapes in scene order.
pub fn default_scene() -> (SceneAccel, prism_scene::Scene) {
    let scene = prism_scene::builtin_default();
    let meshes: Vec<Arc<MeshAccel>> = scene
        .meshes
        .iter()
        .map(|m| {
            let tris = m
                .triangles
                .iter()
                .map(|t| t.map(|i| m.positions[i as usize]))
                .collect();
            Arc::new(MeshAccel::build(tris).expect("the default scene's meshes build"))
        })
        .collect();
    let instances: Vec<_> = scene
        .instances
        .iter()
        .map(|i| (Arc::clone(&meshes[i.mesh as usize]), i.world_from_object))
        .collect();
    let shapes = scene.shapes.iter().map(|s| s.geometry).collect();
    let accel = SceneAccel::build(&instances, shapes).expect("the default scene builds");
    (accel, scene)
}

/// The viewer's camera rays of a `width × height` frame (pixel centres, row by row,
/// [`Camera::shutter_ray`]).
pub fn camera_rays(scene: &prism_scene::Scene, width: u32, height: u32) -> Vec<Ray> {
    let camera = Camera::new(&scene.camera, width, height);
    (0..height)
        .flat_map(|y| (0..width).map(move |x| (x, y)))
        .map(|(x, y)| camera.shutter_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5)))
        .collect()
}

/// From every hit of `rays`, a shadow segment toward each point light the surface faces, as
/// the Whitted integrator makes them (origin offset along the geometric normal on the
/// light's side, `t_max` the distance), grouped by light. The normal is the sphere's radial
/// one or the floor's `+Y`: enough for the default scene, whose meshes are all flat floors.
pub fn shadow_rays(accel: &SceneAccel, scene: &prism_scene::Scene, rays: &[Ray]) -> Vec<Ray> {
    let mut hits = vec![None; rays.len()];
    accel.closest_hits(rays, &mut hits);
    let first_shape = accel.triangle_count();
    let lights: Vec<Vec3> = scene
        .lights
        .iter()
        .filter_map(|l| match *l {
            prism_core::Light::Point { position, .. } => Some(position),
            _ => None,
        })
        .collect();
    let mut out = Vec::new();
    for light in lights {
        for (ray, hit) in rays.iter().zip(&hits) {
            let Some(hit) = hit else { continue };
            let p = ray.at(hit.t);
            let n = match hit.prim.checked_sub(first_shape) {
                Some(s) => match scene.shapes[s as usize].geometry {
                    prism_core::ShapeGeometry::Sphere { center, .. } => (p - center).normalize(),
                    _ => Vec3::Y,
                },
                None => Vec3::Y,
            };
            let n = if n.dot(ray.dir) > 0.0 { -n } else { n };
            if n.dot(light - p) <= 0.0 {
                continue;
            }
            let origin = offset_ray_origin(p, n);
            let to = light - origin;
            let d = to.length();
            out.push(Ray::segment(origin, to / d, d));
        }
    }
    out
}
