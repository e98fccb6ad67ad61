//! Builds the BVH2 and the 8-wide BVH over an OBJ mesh and traces the primary rays of an
//! 800×512 pinhole camera framing it, single-threaded, reporting build time and Mrays/s.
//!
//! ```text
//! cargo run --release -p prism-bvh --example trace_mesh [-- path/to/mesh.obj] [--build-only] [--reps N] [--subdivide N]
//! ```
//! Build times are the best of 5, in wall-clock time and in CPU time of all threads (which a
//! busy shared machine disturbs less).
//! Without an argument it loads the Stanford bunny from `../shared/scenes`. The checksum
//! (hits, sum of t) is printed per accelerator: all of them must agree exactly.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use prism_bvh::{BuildParams, Kernel, RayQuery, Triangle, TriangleBvh, TriangleBvh8};
use prism_math::{Aabb, Ray, Vec3};

const WIDTH: usize = 800;
const HEIGHT: usize = 512;

/// One ray per pixel centre of a pinhole camera looking down −Z at the mesh, 40° vertical
/// field of view, placed so the bounding sphere fits the frame.
fn primary_rays(bounds: &Aabb) -> Vec<Ray> {
    let c = bounds.center();
    let r = 0.5 * bounds.extent().length();
    let half = (20.0f32).to_radians().tan();
    let eye = c + Vec3::new(0.0, 0.0, 1.05 * r / half);
    let aspect = WIDTH as f32 / HEIGHT as f32;
    let mut rays = Vec::with_capacity(WIDTH * HEIGHT);
    for y in 0..HEIGHT {
        for x in 0..WIDTH {
            let u = (2.0 * (x as f32 + 0.5) / WIDTH as f32 - 1.0) * half * aspect;
            let v = (1.0 - 2.0 * (y as f32 + 0.5) / HEIGHT as f32) * half;
            rays.push(Ray::new(eye, Vec3::new(u, v, -1.0).normalize()));
        }
    }
    rays
}

/// Best of `reps` runs over all rays: (Mrays/s, hits, sum of t).
fn trace(acc: &impl RayQuery, rays: &[Ray], reps: usize, any: bool) -> (f64, usize, f64) {
    let mut best = f64::INFINITY;
    let (mut hits, mut sum_t) = (0, 0.0);
    for _ in 0..reps {
        let start = Instant::now();
        hits = 0;
        sum_t = 0.0f64;
        for ray in rays {
            if any {
                hits += usize::from(acc.any_hit(ray));
            } else if let Some(h) = acc.closest_hit(ray) {
                hits += 1;
                sum_t += h.t as f64;
            }
        }
        best = best.min(start.elapsed().as_secs_f64());
    }
    (rays.len() as f64 / best / 1e6, hits, sum_t)
}

/// Nanoseconds all threads of this process have run on a CPU (the first field of each
/// `/proc/self/task/*/schedstat`, Linux), so that a busy shared machine disturbs the build
/// timings less than wall-clock time does; `None` where that is not readable.
fn process_cpu_ns() -> Option<u64> {
    let mut sum = 0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        sum += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(sum)
}

/// Best of `reps` builds: (result, wall-clock ms, CPU ms of all threads or NaN).
fn time_build<T>(reps: usize, f: impl Fn() -> T) -> (T, f64, f64) {
    let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
    let mut out = None;
    for _ in 0..reps {
        let cpu = process_cpu_ns();
        let start = Instant::now();
        out = Some(f());
        best = best.min(start.elapsed().as_secs_f64() * 1e3);
        let cpu = match (cpu, process_cpu_ns()) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-6,
            _ => f64::NAN,
        };
        best_cpu = best_cpu.min(cpu);
    }
    (out.unwrap(), best, best_cpu)
}

fn main() {
    // `--build-only`: stop after the build timings (for profiling the builder).
    let build_only = std::env::args().any(|a| a == "--build-only");
    // `--reps N`: timed runs per measurement, the best is reported (default 3).
    let args: Vec<String> = std::env::args().collect();
    let reps = args
        .iter()
        .position(|a| a == "--reps")
        .and_then(|i| args.get(i + 1)?.parse().ok())
        .unwrap_or(3usize);
    let path = args
        .iter()
        .skip(1)
        .find(|a| !a.starts_with("--") && a.parse::<usize>().is_err())
        .cloned()
        .unwrap_or_else(|| {
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../../shared/scenes/stanford-bunny-obj/stanford-bunny.obj"
            )
            .to_string()
        });
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut tris: Vec<Triangle> = common::read_obj(&text);
    // `--subdivide N`: split every triangle 1 → 4 at its edge midpoints, N times (the bunny
    // at N = 2 has 1.1 million triangles).
    let subdivide = args
        .iter()
        .position(|a| a == "--subdivide")
        .and_then(|i| args.get(i + 1)?.parse().ok())
        .unwrap_or(0usize);
    for _ in 0..subdivide {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a));
                [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
            })
            .collect();
    }
    let bounds = Aabb::from_points(tris.iter().flatten().copied());
    let rays = primary_rays(&bounds);
    println!(
        "{path}: {} triangles, {} primary rays ({WIDTH}x{HEIGHT}), SIMD kernel {:?}",
        tris.len(),
        rays.len(),
        Kernel::detect()
    );

    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (bvh2, ms2, cpu2) = one.install(|| {
        time_build(5, || {
            TriangleBvh::new(&tris, &BuildParams::default()).unwrap()
        })
    });
    let (bvh8, ms8, cpu8) = one.install(|| {
        time_build(5, || {
            TriangleBvh8::new(&tris, &TriangleBvh8::params()).unwrap()
        })
    });
    let (_, ms8_par, _) = time_build(5, || {
        TriangleBvh8::new(&tris, &TriangleBvh8::params()).unwrap()
    });
    let threads = rayon::current_num_threads();
    println!(
        "build, 1 thread: BVH2 {ms2:.1} ms (CPU {cpu2:.1} ms), BVH8 {ms8:.1} ms (CPU {cpu8:.1} ms); BVH8 with {threads} threads: {ms8_par:.1} ms"
    );
    println!(
        "memory: BVH2 {:.1} B/tri, BVH8 {:.1} B/tri ({} nodes, {} groups); BVH2 SAH cost {:.2}",
        bvh2.memory_bytes() as f64 / tris.len() as f64,
        bvh8.memory_bytes() as f64 / tris.len() as f64,
        bvh8.nodes().len(),
        bvh8.groups().len(),
        bvh2.bvh().sah_cost()
    );
    if build_only {
        return;
    }
    let scalar8 = bvh8.clone().with_kernel(Kernel::Scalar);
    for (name, any) in [("closest", false), ("any", true)] {
        let (m2, h2, s2) = trace(&bvh2, &rays, reps, any);
        let (ms, hs, ss) = trace(&scalar8, &rays, reps, any);
        let (m8, h8, s8) = trace(&bvh8, &rays, reps, any);
        println!(
            "{name:>7}, 1 thread: BVH2 {m2:6.2} Mrays/s | BVH8 scalar {ms:6.2} | BVH8 {:?} {m8:6.2}  ({:.2}x BVH2)",
            bvh8.kernel(),
            m8 / m2
        );
        println!("         checksum: hits {h2} / {hs} / {h8}, sum t {s2:.6} / {ss:.6} / {s8:.6}");
        assert!(
            h2 == h8 && hs == h8 && s2 == s8 && ss == s8,
            "accelerators disagree"
        );
    }
}
