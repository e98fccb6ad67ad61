//! The batched queries on the default scene: one frame of the viewer's camera rays and the
//! shadow rays from their hits answer exactly as the one-ray queries.

#[path = "support/default_frame.rs"]
mod default_frame;

use prism_cpu::accel::Hit;

fn bits(h: Option<Hit>) -> Option<(u32, u32, u32, u32)> {
    h.map(|h| (h.t.to_bits(), h.prim, h.b1.to_bits(), h.b2.to_bits()))
}

#[test]
fn default_scene_frame_matches_the_one_ray_queries() {
    let (accel, scene) = default_frame::default_scene();
    let camera = default_frame::camera_rays(&scene, 800, 512);
    let mut hits = vec![None; camera.len()];
    accel.closest_hits(&camera, &mut hits);
    let mut n_hits = 0;
    for (i, (ray, hit)) in camera.iter().zip(&hits).enumerate() {
        assert_eq!(bits(*hit), bits(accel.closest_hit(ray)), "camera ray {i}");
        n_hits += usize::from(hit.is_some());
    }
    // Most of the frame is floor and spheres: the comparison is not of empty answers.
    assert!(n_hits > camera.len() / 2, "{n_hits} hits");
    let shadow = default_frame::shadow_rays(&accel, &scene, &camera);
    let mut blocked = vec![false; shadow.len()];
    accel.any_hits(&shadow, &mut blocked);
    for (i, (ray, b)) in shadow.iter().zip(&blocked).enumerate() {
        assert_eq!(*b, accel.any_hit(ray), "shadow ray {i}");
    }
    let n_blocked = blocked.iter().filter(|&&b| b).count();
    assert!(
        n_blocked > 0 && n_blocked < shadow.len(),
        "{n_blocked} of {} blocked",
        shadow.len()
    );
}
