//! Measures the batched queries against the one-ray loop on one frame of the default scene:
//! the viewer's 800×512 camera rays (closest hit) and the shadow rays from their hits toward
//! both lights (any hit).
//!
//! `cargo run --release -p prism-cpu --example batch_queries -- [closest|any] [loop|batch]
//! [repeats] [batch size]` prints the best wall time per ray over the repeats and a checksum
//! (the same for `loop` and `batch`). For instruction counts run it under callgrind with
//! `--toggle-collect='*one_ray_loop*'` or `--toggle-collect='*batched*'`.

#[path = "../tests/support/default_frame.rs"]
mod default_frame;

use prism_cpu::accel::{Hit, SceneAccel};
use prism_math::Ray;
use std::time::Instant;

/// The closest hits ray by ray, as the integrators ask for them today.
#[inline(never)]
fn one_ray_loop_closest(accel: &SceneAccel, rays: &[Ray], hits: &mut [Option<Hit>]) {
    for (r, h) in rays.iter().zip(hits) {
        *h = accel.closest_hit(r);
    }
}

/// The occlusion of each ray, ray by ray.
#[inline(never)]
fn one_ray_loop_any(accel: &SceneAccel, rays: &[Ray], blocked: &mut [bool]) {
    for (r, b) in rays.iter().zip(blocked) {
        *b = accel.any_hit(r);
    }
}

/// The closest hits in batches of `n` rays (what a wavefront integrator hands over).
#[inline(never)]
fn batched_closest(accel: &SceneAccel, rays: &[Ray], hits: &mut [Option<Hit>], n: usize) {
    for (r, h) in rays.chunks(n).zip(hits.chunks_mut(n)) {
        accel.closest_hits(r, h);
    }
}

/// The occlusion in batches of `n` rays.
#[inline(never)]
fn batched_any(accel: &SceneAccel, rays: &[Ray], blocked: &mut [bool], n: usize) {
    for (r, b) in rays.chunks(n).zip(blocked.chunks_mut(n)) {
        accel.any_hits(r, b);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let query = args.first().map_or("closest", String::as_str);
    let mode = args.get(1).map_or("batch", String::as_str);
    let repeats: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let n: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(256);
    let (accel, scene) = default_frame::default_scene();
    let camera = default_frame::camera_rays(&scene, 800, 512);
    let rays = match query {
        "closest" => camera,
        "any" => default_frame::shadow_rays(&accel, &scene, &camera),
        other => panic!("query must be closest or any, got {other}"),
    };
    let mut hits = vec![None; rays.len()];
    let mut blocked = vec![false; rays.len()];
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let start = Instant::now();
        match (query, mode) {
            ("closest", "loop") => one_ray_loop_closest(&accel, &rays, &mut hits),
            ("closest", "batch") => batched_closest(&accel, &rays, &mut hits, n),
            ("any", "loop") => one_ray_loop_any(&accel, &rays, &mut blocked),
            ("any", "batch") => batched_any(&accel, &rays, &mut blocked, n),
            _ => panic!("mode must be loop or batch, got {mode}"),
        }
        best = best.min(start.elapsed().as_secs_f64());
    }
    let t_sum: f64 = hits.iter().flatten().map(|h| h.t as f64).sum();
    let n_hits = hits.iter().flatten().count();
    let n_blocked = blocked.iter().filter(|&&b| b).count();
    println!(
        "{query} {mode} (batch {n}): {} rays, best of {repeats}: {:.2} ns/ray; \
         {n_hits} hits, t sum {t_sum:.6}, {n_blocked} blocked",
        rays.len(),
        best * 1e9 / rays.len() as f64
    );
}
