//! Traces a `prism bench rays` ray file through a `TriangleBvh8` over a `.tri` soup, one
//! thread: the same files, checksums and figure (Mrays/s) as `prism bench rays` and the Embree
//! harness in `bench/embree/`, without the rest of Prism (fast to rebuild; for profiling).
//!
//! ```text
//! cargo run --release -p prism-bvh --example trace_rays -- MESH.tri RAYS [closest|any]
//!     [--reps N] [--scalar] [--max-leaf N] [--traversal-cost C] [--bins N] [--high] [--packet]
//!     [--build-reps N] [--tally] [--group-cost C [--bvh2-leaf N]] [--dump PATH]
//! ```
//! `build_cpu_ms` is the build's CPU time summed over all threads (`RAYON_NUM_THREADS=1` for
//! one); `--build-reps N` reports the best of `N` builds in one process (as the Embree harness
//! does). `tree_digest` hashes the whole tree (nodes, groups, triangle indices), so two builds
//! that must agree can be compared on any mesh. Times are in thread CPU time (`/proc/thread-self/schedstat`), so that a busy shared machine
//! disturbs them less than wall-clock time: the best of `--reps` (default 5) samples of at
//! least 0.25 s each (`--reps 1`: one pass, for callgrind).
//! `--packet` traces consecutive runs of 16 rays with the packet queries
//! (`closest_hit_packet`, `any_hit_packet`), as `prism bench rays --packet 16` does.
//! `--tally` (closest hit only) also prints the node tests and triangle-group tests per ray
//! (`closest_hit_tallied`, the subtract form's visits), untimed.
//! `--group-cost C` lets the collapse choose the leaves (`WideLeaves::Chosen`: a BVH2 down to
//! leaves of `--bvh2-leaf N`, default 4, merged into lanes of up to `--max-leaf` triangles; a
//! group test costs `C` node tests); `--dump PATH` writes each ray's closest hit (`u32`
//! triangle, `u32::MAX` for none, and `f32` t), to compare two trees ray by ray.
//! `--scalar` forces the portable kernel; `--high` builds with spatial splits (SBVH). The tracing runs in `trace_all` (never inlined), so
//! `valgrind --tool=callgrind --toggle-collect='*trace_all*'` counts the traversal alone.
//! Formats (little-endian `f32`, no header): `.tri` 9 per triangle; rays 8 per ray
//! (`origin.xyz tmin dir.xyz tmax`); a ray is traced from `origin + tmin·dir` over
//! `tmax − tmin`.

use std::time::Instant;

use prism_bvh::{Kernel, PACKET, RayQuery, Tally, Triangle, TriangleBvh8};
use prism_math::{Ray, Vec3};

/// Seconds this thread has run on a CPU (Linux `/proc/thread-self/schedstat`, nanoseconds), so
/// that time spent descheduled on a busy shared machine is not counted; wall-clock time where
/// that file is absent.
fn cpu_seconds(wall: &Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .map_or_else(|| wall.elapsed().as_secs_f64(), |ns| ns as f64 * 1e-9)
}

/// Nanoseconds all threads of this process have run on a CPU (the first field of each
/// `/proc/self/task/*/schedstat`), for the build time; 0 where that is not readable.
fn process_cpu_ns() -> u64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .sum()
}

fn read_f32s(path: &str, per: usize) -> Vec<f32> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert!(bytes.len().is_multiple_of(4 * per), "{path}: bad size");
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

/// An FNV-1a digest of the whole accelerator (every node's bounds bits and child references,
/// every group's vertex bits, every lane's triangle index): equal digests mean the same tree,
/// so a build change that must not change trees can be checked on a large mesh.
fn tree_digest(bvh: &TriangleBvh8) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |w: u32| {
        for b in w.to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for n in bvh.nodes() {
        n.bounds.iter().flatten().for_each(|f| eat(f.to_bits()));
        n.children.iter().for_each(|&c| eat(c));
    }
    for g in bvh.groups() {
        g.v.iter().flatten().for_each(|f| eat(f.to_bits()));
    }
    bvh.group_prims().iter().flatten().for_each(|&p| eat(p));
    h
}

/// Node tests and triangle-group tests, summed over rays (each `prims` report is one group).
#[derive(Default)]
struct Tests {
    nodes: u64,
    groups: u64,
}

impl Tally for Tests {
    fn node(&mut self) {
        self.nodes += 1;
    }
    fn prims(&mut self, _n: u32) {
        self.groups += 1;
    }
}

/// Every ray once: (hits, sum of t).
#[inline(never)]
fn trace_all(bvh: &TriangleBvh8, rays: &[Ray], any: bool, packet: bool) -> (u64, f64) {
    let (mut hits, mut sum_t) = (0u64, 0.0f64);
    if packet {
        let mut found = [None; PACKET];
        for chunk in rays.chunks(PACKET) {
            if any {
                hits += u64::from(bvh.any_hit_packet(chunk).count_ones());
            } else {
                let found = &mut found[..chunk.len()];
                bvh.closest_hit_packet(chunk, found);
                for h in found.iter().flatten() {
                    hits += 1;
                    sum_t += h.t as f64;
                }
            }
        }
        return (hits, sum_t);
    }
    for ray in rays {
        if any {
            hits += u64::from(bvh.any_hit(ray));
        } else if let Some(h) = bvh.closest_hit(ray) {
            hits += 1;
            sum_t += h.t as f64;
        }
    }
    (hits, sum_t)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |f: &str| args.iter().any(|a| a == f);
    let reps: usize = args
        .iter()
        .position(|a| a == "--reps")
        .and_then(|i| args.get(i + 1)?.parse().ok())
        .unwrap_or(5);
    let pos: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !a.starts_with("--") && (*i == 0 || !args[i - 1].starts_with("--")))
        .map(|(_, a)| a)
        .collect();
    assert!(
        pos.len() >= 2,
        "usage: trace_rays MESH.tri RAYS [closest|any] [--reps N] [--scalar]"
    );
    let any = pos.get(2).is_some_and(|q| q.as_str() == "any");
    let tris: Vec<Triangle> = read_f32s(pos[0], 9)
        .chunks_exact(9)
        .map(|c| {
            [
                Vec3::new(c[0], c[1], c[2]),
                Vec3::new(c[3], c[4], c[5]),
                Vec3::new(c[6], c[7], c[8]),
            ]
        })
        .collect();
    let rays: Vec<Ray> = read_f32s(pos[1], 8)
        .chunks_exact(8)
        .map(|c| {
            let (o, d) = (Vec3::new(c[0], c[1], c[2]), Vec3::new(c[4], c[5], c[6]));
            Ray::segment(o + c[3] * d, d, c[7] - c[3])
        })
        .collect();
    let num = |f: &str| {
        args.iter()
            .position(|a| a == f)
            .and_then(|i| args.get(i + 1)?.parse::<f32>().ok())
    };
    let mut params = TriangleBvh8::params();
    if let Some(n) = num("--max-leaf") {
        params.max_leaf_size = n as u32;
    }
    if let Some(b) = num("--bins") {
        params.bins = b as usize;
    }
    if let Some(c) = num("--traversal-cost") {
        params.traversal_cost = c;
    }
    if flag("--high") {
        params.quality = prism_bvh::BuildQuality::High;
    }
    // `--group-cost C [--bvh2-leaf N]`: the collapse chooses the leaves (a BVH2 down to
    // leaves of N, default 4; a group test costing C node tests).
    if let Some(group_cost) = num("--group-cost") {
        params.wide_leaves = prism_bvh::WideLeaves::Chosen {
            bvh2_leaf_size: num("--bvh2-leaf").map_or(4, |n| n as u32),
            group_cost,
        };
    }
    // `--build-reps N`: the best of N builds in this process, the previous tree dropped before
    // each (as the Embree harness releases its scene), so that both reuse freed memory alike.
    let builds = num("--build-reps").map_or(1, |n| n.max(1.0) as usize);
    let (mut build_ms, mut build_cpu_ms) = (f64::INFINITY, f64::INFINITY);
    let mut built = None;
    for _ in 0..builds {
        drop(built.take());
        let (start, cpu) = (Instant::now(), process_cpu_ns());
        built = Some(TriangleBvh8::new(&tris, &params).expect("build"));
        build_ms = build_ms.min(start.elapsed().as_secs_f64() * 1e3);
        build_cpu_ms = build_cpu_ms.min((process_cpu_ns() - cpu) as f64 * 1e-6);
    }
    let mut bvh = built.expect("at least one build");
    if flag("--scalar") {
        bvh = bvh.with_kernel(Kernel::Scalar);
    }
    if flag("--tally") && !any {
        let mut tests = Tests::default();
        for ray in &rays {
            bvh.closest_hit_tallied(ray, &mut tests);
        }
        println!(
            "{{\"node_tests_per_ray\":{:.4},\"group_tests_per_ray\":{:.4}}}",
            tests.nodes as f64 / rays.len() as f64,
            tests.groups as f64 / rays.len() as f64
        );
    }
    // `--dump PATH`: each ray's closest hit (triangle index, `u32::MAX` for none, and `t`,
    // little-endian), to find the rays two trees answer differently.
    if let Some(path) = args
        .iter()
        .position(|a| a == "--dump")
        .and_then(|i| args.get(i + 1))
    {
        let mut out = Vec::with_capacity(8 * rays.len());
        for ray in &rays {
            let (p, t) = bvh
                .closest_hit(ray)
                .map_or((u32::MAX, 0.0), |h| (h.prim, h.t));
            out.extend(p.to_le_bytes());
            out.extend(t.to_le_bytes());
        }
        std::fs::write(path, out).unwrap_or_else(|e| panic!("{path}: {e}"));
    }
    let mut best = f64::INFINITY;
    let mut result = (0, 0.0);
    // Each sample repeats the whole ray set for at least 0.25 s of thread CPU time (the
    // schedstat clock advances in scheduler ticks); the best sample is reported.
    let wall = Instant::now();
    for _ in 0..reps.max(1) {
        let start = cpu_seconds(&wall);
        let mut passes = 0u32;
        let mut elapsed;
        loop {
            result = trace_all(&bvh, &rays, any, flag("--packet"));
            passes += 1;
            elapsed = cpu_seconds(&wall) - start;
            if elapsed >= 0.25 || reps == 1 {
                break;
            }
        }
        best = best.min(elapsed / f64::from(passes));
    }
    println!(
        "{{\"engine\":\"prism-bvh\",\"mode\":\"{}\",\"kernel\":\"{:?}\",\"triangles\":{},\"rays\":{},\
         \"query\":\"{}\",\"build_ms\":{build_ms:.3},\"build_cpu_ms\":{build_cpu_ms:.3},\"references\":{},\"bytes_per_triangle\":{:.2},\"nodes\":{},\"groups\":{},\"tree_digest\":\"{:016x}\",\"mrays_per_second\":{:.3},\"hits\":{},\"sum_t\":{:.6}}}",
        if flag("--packet") {
            "packet16"
        } else {
            "single"
        },
        bvh.kernel(),
        tris.len(),
        rays.len(),
        if any { "any" } else { "closest" },
        bvh.reference_count(),
        bvh.memory_bytes() as f64 / tris.len() as f64,
        bvh.nodes().len(),
        bvh.groups().len(),
        tree_digest(&bvh),
        rays.len() as f64 / best / 1e6,
        result.0,
        result.1
    );
}
