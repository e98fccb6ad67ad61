//! The BVH2 triangle accelerator against brute force, on random and degenerate inputs.

mod common;

use common::*;
use prism_bvh::{BuildParams, Bvh, RayQuery, Triangle, TriangleBvh};
use prism_math::{Aabb, Ray, Vec3};
use proptest::prelude::*;

fn params_variants() -> Vec<BuildParams> {
    vec![
        BuildParams::default(),
        BuildParams {
            bins: 4,
            max_leaf_size: 1,
            ..Default::default()
        },
        BuildParams {
            bins: 32,
            max_leaf_size: 16,
            traversal_cost: 3.0,
            leaf_block: 4,
            ..Default::default()
        },
        // Force the parallel paths even on small inputs.
        BuildParams {
            parallel_threshold: 2,
            ..Default::default()
        },
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(48), ..ProptestConfig::default() })]

    /// Closest hit (triangle and exact t) and any hit equal brute force on random soups.
    #[test]
    fn closest_and_any_hit_equal_brute_force(seed in any::<u64>(), n in 0usize..300, p in 0usize..4) {
        let mut rng = Rng(seed);
        let tris = soup(&mut rng, n);
        let bvh = TriangleBvh::new(&tris, &params_variants()[p]).unwrap();
        bvh.validate(&tris).unwrap();
        let rays = rays(&mut rng, &tris, 64);
        check_queries(&bvh, &tris, &rays, "bvh2");
    }

    /// After moving every vertex, a refit tree validates and still answers like brute force.
    #[test]
    fn refit_keeps_validity_and_results(seed in any::<u64>(), n in 1usize..200, scale in 0.0f32..5.0) {
        let mut rng = Rng(seed);
        let tris = soup(&mut rng, n);
        let mut bvh = TriangleBvh::new(&tris, &BuildParams::default()).unwrap();
        let moved: Vec<Triangle> = tris
            .iter()
            .map(|t| {
                let shift = scale * rng.vec(-1.0, 1.0);
                [t[0] + shift, t[1] + scale * rng.vec(-0.2, 0.2), t[2] + shift]
            })
            .collect();
        bvh.refit(&moved).unwrap();
        bvh.validate(&moved).unwrap();
        prop_assert!(bvh.validate(&tris).is_err() || scale == 0.0 || moved == tris);
        let rays = rays(&mut rng, &moved, 48);
        check_queries(&bvh, &moved, &rays, "bvh2 refit");
    }
}

#[test]
fn degenerate_inputs_validate_and_answer() {
    let p = Vec3::new(1.0, 2.0, 3.0);
    let one: Triangle = [p, p + Vec3::X, p + Vec3::Y];
    let cases: Vec<(&str, Vec<Triangle>)> = vec![
        ("empty", vec![]),
        ("one", vec![one]),
        // Every centroid equal: no plane separates them, the builder must split by count.
        ("identical", vec![one; 20_000]),
        (
            "same centroid, different sizes",
            (1..400)
                .map(|i| {
                    let s = i as f32 * 0.01;
                    [
                        p - s * Vec3::X,
                        p + s * Vec3::X + s * Vec3::Y,
                        p - s * Vec3::Y,
                    ]
                })
                .collect(),
        ),
        ("flat grid", flat_grid(40, 30)),
        ("points", vec![[p, p, p]; 100]),
    ];
    let mut rng = Rng(7);
    for (name, tris) in cases {
        for params in params_variants() {
            let bvh = TriangleBvh::new(&tris, &params).unwrap();
            bvh.validate(&tris)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(
                bvh.bvh().depth() <= params.max_sah_depth + 28,
                "{name}: depth {}",
                bvh.bvh().depth()
            );
            let mut rays = rays(&mut rng, &tris, 64);
            // Straight down onto the plane z = 0 and onto p, through vertices and edges.
            rays.extend(
                (0..40)
                    .map(|i| Ray::new(Vec3::new(i as f32 * 0.5, i as f32 * 0.25, 5.0), -Vec3::Z)),
            );
            rays.push(Ray::new(p + Vec3::new(0.25, 0.25, 1.0), -Vec3::Z));
            check_queries(&bvh, &tris, &rays, name);
        }
    }
}

#[test]
fn a_ray_through_shared_edges_of_a_flat_grid_always_hits() {
    let tris = flat_grid(16, 16);
    let bvh = TriangleBvh::new(&tris, &BuildParams::default()).unwrap();
    // Rays through every grid vertex, every edge midpoint and every diagonal, from a slant.
    // (Interior points only: a ray aimed at the mesh's outer boundary may round either way.)
    for j in 1..32 {
        for i in 1..32 {
            let target = Vec3::new(i as f32 * 0.5, j as f32 * 0.5, 0.0);
            let o = Vec3::new(3.1, -2.7, 9.0);
            let ray = Ray::new(o, (target - o).normalize());
            let inside = (0.0..=16.0).contains(&target.x) && (0.0..=16.0).contains(&target.y);
            assert_eq!(bvh.any_hit(&ray), inside, "{target}");
            assert_eq!(bvh.closest_hit(&ray).is_some(), inside, "{target}");
        }
    }
}

#[test]
fn build_is_deterministic_across_thread_counts() {
    let mut rng = Rng(99);
    // Above the parallel-binning size (65 536) as well as the parallel-subtree threshold.
    let tris = soup(&mut rng, 70_000);
    let params = BuildParams {
        parallel_threshold: 64,
        ..Default::default()
    };
    let build = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| TriangleBvh::new(&tris, &params).unwrap())
    };
    let (a, b) = (build(1), build(4));
    let bits = |bvh: &TriangleBvh| -> Vec<(u32, u32, [u32; 6])> {
        bvh.bvh()
            .nodes()
            .iter()
            .map(|n| {
                (
                    n.left_or_first,
                    n.count,
                    [
                        n.min[0].to_bits(),
                        n.min[1].to_bits(),
                        n.min[2].to_bits(),
                        n.max[0].to_bits(),
                        n.max[1].to_bits(),
                        n.max[2].to_bits(),
                    ],
                )
            })
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.bvh().prim_indices(), b.bvh().prim_indices());
    a.validate(&tris).unwrap();
}

#[test]
fn generic_bvh_refit_and_errors() {
    let boxes: Vec<Aabb> = (0..100)
        .map(|i| Aabb::new(Vec3::splat(i as f32), Vec3::splat(i as f32 + 1.0)))
        .collect();
    let mut bvh = Bvh::build(&boxes, &BuildParams::default()).unwrap();
    let moved: Vec<Aabb> = boxes
        .iter()
        .map(|b| Aabb::new(b.min * 2.0, b.max * 2.0))
        .collect();
    assert!(bvh.refit(&boxes[..10]).is_err());
    bvh.refit(&moved).unwrap();
    bvh.validate(&moved).unwrap();
    assert!(bvh.validate(&boxes).is_err());
    assert!(bvh.sah_cost() > 0.0);
    assert!(
        Bvh::build(
            &boxes,
            &BuildParams {
                max_leaf_size: 0,
                ..Default::default()
            }
        )
        .is_err()
    );
}

#[test]
fn bunny_closest_hits_equal_brute_force() {
    let Some(tris) = bunny() else {
        eprintln!("shared/scenes/stanford-bunny-obj not found; skipped");
        return;
    };
    assert_eq!(tris.len(), 69_451);
    let bvh = TriangleBvh::new(&tris, &BuildParams::default()).unwrap();
    bvh.validate(&tris).unwrap();
    let b = Aabb::from_points(tris.iter().flatten().copied());
    let mut rng = Rng(1);
    let rays: Vec<Ray> = (0..150)
        .map(|_| {
            let o = b.center() + 2.0 * b.extent().length() * rng.dir();
            let target = b.min + rng.vec(0.0, 1.0) * b.extent();
            Ray::new(o, (target - o).normalize())
        })
        .collect();
    check_queries(&bvh, &tris, &rays, "bunny bvh2");
}
