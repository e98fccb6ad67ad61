//! The 8-wide BVH (both kernels) against brute force and against the BVH2.

mod common;

use common::*;
use prism_bvh::{
    BuildParams, BuildQuality, Bvh, Bvh8, Kernel, RayQuery, TraversalCounts, Triangle, TriangleBvh,
    TriangleBvh8, WatertightRay, WideLeaves, intersect_triangle,
};
use prism_math::{Aabb, Ray, Vec3};
use proptest::prelude::*;

fn params_variants() -> Vec<BuildParams> {
    vec![
        TriangleBvh8::params(),
        BuildParams {
            max_leaf_size: 1,
            leaf_block: 1,
            bins: 4,
            ..Default::default()
        },
        BuildParams {
            max_leaf_size: 32,
            leaf_block: 4,
            traversal_cost: 4.0,
            ..Default::default()
        },
        BuildParams {
            parallel_threshold: 2,
            ..TriangleBvh8::params()
        },
        high(),
        // Spatial splits down to one triangle per leaf, subtrees in parallel.
        BuildParams {
            max_leaf_size: 1,
            leaf_block: 1,
            bins: 4,
            parallel_threshold: 2,
            quality: BuildQuality::High,
            ..Default::default()
        },
        chosen(),
        // The collapse choosing lanes of up to 32 from spatial splits down to single
        // triangles (a merged subtree may hold a triangle twice), subtrees in parallel.
        BuildParams {
            max_leaf_size: 32,
            bins: 4,
            parallel_threshold: 2,
            quality: BuildQuality::High,
            wide_leaves: WideLeaves::Chosen {
                bvh2_leaf_size: 1,
                group_cost: 0.5,
            },
            ..TriangleBvh8::params()
        },
    ]
}

/// The default wide build with the leaves chosen by the collapse (`WideLeaves::Chosen`).
fn chosen() -> BuildParams {
    BuildParams {
        wide_leaves: WideLeaves::Chosen {
            bvh2_leaf_size: 4,
            group_cost: 1.4,
        },
        ..TriangleBvh8::params()
    }
}

/// The default wide build with spatial splits (SBVH).
fn high() -> BuildParams {
    BuildParams {
        quality: BuildQuality::High,
        ..TriangleBvh8::params()
    }
}

/// Both kernels of the wide BVH (the SIMD one where the CPU has it).
fn both_kernels(tris: &[Triangle], params: &BuildParams) -> [TriangleBvh8; 2] {
    let bvh = TriangleBvh8::new(tris, params).unwrap();
    [bvh.clone(), bvh.with_kernel(Kernel::Scalar)]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(48), ..ProptestConfig::default() })]

    /// Closest (triangle, exact t) and any hit equal brute force, for both kernels.
    #[test]
    fn wide_equals_brute_force(seed in any::<u64>(), n in 0usize..400, p in 0usize..8) {
        let mut rng = Rng(seed);
        let tris = soup(&mut rng, n);
        let rays = rays(&mut rng, &tris, 64);
        for bvh in both_kernels(&tris, &params_variants()[p]) {
            bvh.validate(&tris).unwrap();
            prop_assert_eq!(bvh.triangle_count(), n);
            check_queries(&bvh, &tris, &rays, &format!("bvh8 {:?}", bvh.kernel()));
        }
    }

    /// The wide BVH returns exactly the BVH2's hits (t, barycentrics; the same triangle
    /// except at exact ties).
    #[test]
    fn wide_equals_bvh2(seed in any::<u64>(), n in 1usize..400) {
        let mut rng = Rng(seed);
        let tris = soup(&mut rng, n);
        let bvh2 = TriangleBvh::new(&tris, &BuildParams::default()).unwrap();
        let rays = rays(&mut rng, &tris, 64);
        for bvh8 in both_kernels(&tris, &TriangleBvh8::params()) {
            for ray in &rays {
                let (a, b) = (bvh2.closest_hit(ray), bvh8.closest_hit(ray));
                prop_assert_eq!(a.map(|h| h.t.to_bits()), b.map(|h| h.t.to_bits()));
                if let (Some(a), Some(b)) = (a, b)
                    && a.prim == b.prim
                {
                    prop_assert_eq!(a, b);
                }
                prop_assert_eq!(bvh2.any_hit(ray), bvh8.any_hit(ray));
            }
        }
    }

    /// The counting query finds exactly the plain query's hit, and counts the same work with
    /// both kernels; a ray tests at least one node, and a hit at least one triangle.
    #[test]
    fn tallied_query_equals_the_plain_one(seed in any::<u64>(), n in 1usize..400, p in 0usize..8) {
        let mut rng = Rng(seed);
        let tris = soup(&mut rng, n);
        let rays = rays(&mut rng, &tris, 48);
        let [fast, scalar] = both_kernels(&tris, &params_variants()[p]);
        for ray in &rays {
            let (mut a, mut b) = (TraversalCounts::default(), TraversalCounts::default());
            let (ha, hb) = (fast.closest_hit_tallied(ray, &mut a), scalar.closest_hit_tallied(ray, &mut b));
            prop_assert_eq!(ha, fast.closest_hit(ray));
            prop_assert_eq!(hb, scalar.closest_hit(ray));
            prop_assert_eq!(a, b);
            // A node visit tests at most every lane of every group: the tree's references,
            // which spatial splits make more than `n`.
            let lanes = 4 * fast.group_prims().len() as u32;
            prop_assert!(a.nodes >= 1 && a.prims <= lanes * a.nodes);
            if ha.is_some() {
                prop_assert!(a.prims >= 1);
            }
        }
    }

    /// The filtered queries (alpha tests) equal brute force over the accepted candidates: a
    /// filter on the primitive and on the barycentrics (a cut-out across each triangle), with
    /// both kernels; an accept-all filter gives exactly the plain query's hit.
    #[test]
    fn filtered_queries_equal_brute_force(seed in any::<u64>(), n in 1usize..300, p in 0usize..8) {
        let mut rng = Rng(seed);
        let tris = soup(&mut rng, n);
        let rays = rays(&mut rng, &tris, 48);
        let accept = |prim: u32, b1: f32, b2: f32| prim % 3 != 1 && (b1 < 0.5 || b2 > 0.2);
        for bvh in both_kernels(&tris, &params_variants()[p]) {
            for ray in &rays {
                let wray = WatertightRay::new(ray);
                let mut want: Option<prism_bvh::Hit> = None;
                for (i, &[v0, v1, v2]) in tris.iter().enumerate() {
                    let t_max = want.map_or(ray.t_max, |h| h.t);
                    if let Some(h) = intersect_triangle(&wray, t_max, v0, v1, v2)
                        && accept(i as u32, h.b1, h.b2)
                    {
                        want = Some(prism_bvh::Hit { t: h.t, prim: i as u32, b1: h.b1, b2: h.b2 });
                    }
                }
                let got = bvh.closest_hit_filtered(ray, accept);
                prop_assert_eq!(got.map(|h| h.t.to_bits()), want.map(|h| h.t.to_bits()));
                if let (Some(g), Some(w)) = (got, want) && g.prim == w.prim {
                    prop_assert_eq!(g, w);
                }
                prop_assert_eq!(bvh.any_hit_filtered(ray, accept), want.is_some());
                prop_assert_eq!(bvh.closest_hit_filtered(ray, |_, _, _| true), bvh.closest_hit(ray));
                prop_assert_eq!(bvh.any_hit_filtered(ray, |_, _, _| true), bvh.any_hit(ray));
            }
        }
    }

    /// 16-ray packets answer as the one-ray queries: closest `t` bit for bit (the same
    /// triangle and barycentrics unless another is hit at exactly that `t`) and occlusion, for
    /// coherent camera tiles (some with four rays of another octant), shadow-like packets
    /// (scattered origins, one target), random packets (mostly traced one ray at a time) and
    /// partial packets, with finite segments.
    #[test]
    fn packets_equal_single_rays(seed in any::<u64>(), n in 1usize..400, p in 0usize..8) {
        let mut rng = Rng(seed);
        let tris = soup(&mut rng, n);
        let bvh = TriangleBvh8::new(&tris, &params_variants()[p]).unwrap();
        let mut packets: Vec<Vec<Ray>> = Vec::new();
        for k in 0..12 {
            let eye = rng.vec(-12.0, 12.0);
            let target = tris[rng.below(n as u64) as usize][0];
            let fwd = (target - eye).normalize();
            let right = fwd.cross(Vec3::Y).normalize();
            let up = right.cross(fwd);
            let spread = [0.002, 0.05, 0.3][k % 3];
            let light = rng.vec(-12.0, 12.0);
            let tile: Vec<Ray> = (0..16).map(|i| {
                let (x, y) = ((i % 4) as f32 - 1.5, (i / 4) as f32 - 1.5);
                let d = (fwd + spread * (x * right + y * up)).normalize();
                match k % 4 {
                    // Shadow-like: scattered origins toward one point, tmax = its distance;
                    // near the target or all over the scene (packets that give up).
                    3 => {
                        let r = [1.0, 4.0, 12.0][k % 3];
                        let o = target + rng.vec(-r, r);
                        Ray::segment(o, (light - o).normalize(), (light - o).length())
                    }
                    2 => Ray::segment(eye, d, rng.range(0.0, 30.0)),
                    // Four rays of another octant: the packet traces the other twelve.
                    1 if i % 5 == 0 => Ray::new(eye, -d),
                    _ => Ray::new(eye, d),
                }
            }).collect();
            packets.push(tile);
        }
        let random = rays(&mut rng, &tris, 64);
        packets.extend(random.chunks(16).map(|c| c.to_vec()));
        packets.push(random[..5].to_vec());
        for packet in &packets {
            let mut hits = vec![None; packet.len()];
            bvh.closest_hit_packet(packet, &mut hits);
            let occluded = bvh.any_hit_packet(packet);
            for (i, (ray, got)) in packet.iter().zip(&hits).enumerate() {
                let want = bvh.closest_hit(ray);
                prop_assert_eq!(got.map(|h| h.t.to_bits()), want.map(|h| h.t.to_bits()));
                if let (Some(g), Some(w)) = (got, want) && g.prim != w.prim {
                    let [v0, v1, v2] = tris[g.prim as usize];
                    let own = intersect_triangle(&WatertightRay::new(ray), ray.t_max, v0, v1, v2);
                    prop_assert_eq!(own.map(|h| (h.t, h.b1, h.b2)), Some((g.t, g.b1, g.b2)));
                } else {
                    prop_assert_eq!(*got, want);
                }
                prop_assert_eq!(occluded >> i & 1 == 1, bvh.any_hit(ray), "ray {}", i);
            }
            prop_assert_eq!(occluded >> packet.len(), 0);
        }
    }

    /// Refit after moving every vertex: validates, and answers like brute force.
    #[test]
    fn wide_refit(seed in any::<u64>(), n in 1usize..300, scale in 0.0f32..5.0) {
        let mut rng = Rng(seed);
        let tris = soup(&mut rng, n);
        let moved: Vec<Triangle> = tris.iter().map(|t| {
            let s = scale * rng.vec(-1.0, 1.0);
            [t[0] + s, t[1] + s + scale * rng.vec(-0.3, 0.3), t[2] + s]
        }).collect();
        let rays = rays(&mut rng, &moved, 48);
        let [a, b] = both_kernels(&tris, &TriangleBvh8::params());
        let [c, d] = both_kernels(&tris, &high());
        let [e, f] = both_kernels(&tris, &chosen());
        for mut bvh in [a, b, c, d, e, f] {
            bvh.refit(&moved).unwrap();
            bvh.validate(&moved).unwrap();
            check_queries(&bvh, &moved, &rays, "bvh8 refit");
        }
    }

    /// The generic wide BVH over boxes, with a box-intersection closure, equals brute force.
    #[test]
    fn generic_bvh8_over_boxes(seed in any::<u64>(), n in 0usize..300) {
        let mut rng = Rng(seed);
        let boxes: Vec<Aabb> = (0..n).map(|_| {
            let c = rng.vec(-10.0, 10.0);
            Aabb::new(c, c + rng.vec(0.0, 2.0))
        }).collect();
        let mut bvh = Bvh8::build(&boxes, &Bvh8::params()).unwrap();
        bvh.validate(&boxes).unwrap();
        // Spheres inscribed in the boxes, intersected analytically.
        let sphere = |p: u32, r: &Ray| -> Option<f32> {
            let b = boxes[p as usize];
            let (c, rad) = (b.center(), b.extent().min_element() * 0.5);
            let oc = r.origin - c;
            let (bq, cq) = (oc.dot(r.dir), oc.length_squared() - rad * rad);
            let disc = bq * bq - cq;
            if disc < 0.0 { return None; }
            let s = disc.sqrt();
            [-bq - s, -bq + s].into_iter().find(|&t| t > 0.0 && t < r.t_max)
        };
        for k in [Kernel::detect(), Kernel::Scalar] {
            let bvh = bvh.clone().with_kernel(k);
            for _ in 0..32 {
                let ray = Ray::new(rng.vec(-15.0, 15.0), rng.dir());
                let want = (0..n as u32).filter_map(|p| sphere(p, &ray).map(|t| (p, t))).min_by(|a, b| a.1.total_cmp(&b.1));
                let got = bvh.closest_hit(&ray, sphere);
                prop_assert_eq!(got.map(|h| h.1), want.map(|h| h.1));
                prop_assert_eq!(bvh.any_hit(&ray, |p, r| sphere(p, r).is_some()), want.is_some());
            }
        }
        let moved: Vec<Aabb> = boxes.iter().map(|b| Aabb::new(b.min + Vec3::X, b.max + 2.0 * Vec3::X)).collect();
        bvh.refit(&moved).unwrap();
        bvh.validate(&moved).unwrap();
    }
}

/// The counts on hand-built meshes, worked out by hand: one triangle is one root node and one
/// group of one real triangle; a ray missing the root's boxes costs the root test alone; a
/// ray through a large grid costs more than through a small one.
#[test]
fn tallied_counts_on_tiny_meshes() {
    let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let count = |tris: &[Triangle], ray: &Ray| {
        let mut all = Vec::new();
        for bvh in both_kernels(tris, &TriangleBvh8::params()) {
            let mut c = TraversalCounts::default();
            bvh.closest_hit_tallied(ray, &mut c);
            all.push(c);
        }
        assert_eq!(all[0], all[1], "both kernels count alike");
        all[0]
    };
    let down = |x: f32, y: f32| Ray::new(Vec3::new(x, y, 1.0), -Vec3::Z);
    let one = TraversalCounts { nodes: 1, prims: 1 };
    assert_eq!(count(&[tri], &down(0.25, 0.25)), one, "hit");
    // Inside the triangle's box but beside the triangle: still tested.
    assert_eq!(
        count(&[tri], &down(0.9, 0.9)),
        one,
        "box hit, triangle missed"
    );
    let miss = TraversalCounts { nodes: 1, prims: 0 };
    assert_eq!(count(&[tri], &down(5.0, 5.0)), miss, "root missed");
    // Three triangles in one leaf: one group of three real lanes (not four).
    let three = [
        tri,
        tri.map(|v| v + Vec3::Z * 0.1),
        tri.map(|v| v + Vec3::Z * 0.2),
    ];
    let c = count(&three, &down(0.25, 0.25));
    assert_eq!(c, TraversalCounts { nodes: 1, prims: 3 });
    assert_eq!(c.total(), 4);
    // The same hit on a 64×64 grid goes through more levels than on a 2×2 one.
    let (small, big) = (
        count(&flat_grid(2, 2), &down(1.3, 0.6)),
        count(&flat_grid(64, 64), &down(31.3, 30.6)),
    );
    assert!(
        big.nodes > small.nodes && big.total() > small.total(),
        "{small:?} {big:?}"
    );

    // The TLAS (BVH2) counts each node it enters; its closure counts the items.
    let boxes = [
        Aabb::new(Vec3::ZERO, Vec3::ONE),
        Aabb::new(Vec3::new(0.0, 0.0, -3.0), Vec3::new(1.0, 1.0, -2.0)),
    ];
    let tlas = Bvh::build(
        &boxes,
        &BuildParams {
            max_leaf_size: 1,
            ..BuildParams::default()
        },
    )
    .unwrap();
    let mut c = TraversalCounts::default();
    let hit = tlas.closest_hit_tallied(&down(0.5, 0.5), &mut c, |p, _, c| {
        c.prims += 1;
        Some([0.5, 3.5][p as usize])
    });
    assert_eq!(hit, Some((0, 0.5)));
    // Root, then the near leaf (item 0, hit at 0.5); the far leaf is entered at t = 3 > 0.5:
    // culled when popped.
    assert_eq!(c, TraversalCounts { nodes: 2, prims: 1 });
    let mut c = TraversalCounts::default();
    tlas.closest_hit_tallied(&down(5.0, 5.0), &mut c, |_, _, _| None);
    assert_eq!(c, TraversalCounts { nodes: 1, prims: 0 }, "root missed");
}

#[test]
fn wide_degenerate_inputs() {
    let p = Vec3::new(-1.0, 0.5, 2.0);
    let one: Triangle = [p, p + Vec3::X, p + Vec3::Y];
    let cases: Vec<(&str, Vec<Triangle>)> = vec![
        ("empty", vec![]),
        ("one", vec![one]),
        ("identical", vec![one; 20_000]),
        ("flat grid", flat_grid(50, 40)),
        ("points", vec![[p, p, p]; 77]),
    ];
    let mut rng = Rng(3);
    for (name, tris) in cases {
        for params in params_variants() {
            for bvh in both_kernels(&tris, &params) {
                bvh.validate(&tris)
                    .unwrap_or_else(|e| panic!("{name}: {e}"));
                let mut rays = rays(&mut rng, &tris, 64);
                rays.extend(
                    (0..40).map(|i| {
                        Ray::new(Vec3::new(i as f32 * 0.5, i as f32 * 0.25, 5.0), -Vec3::Z)
                    }),
                );
                rays.push(Ray::new(p + Vec3::new(0.25, 0.25, 1.0), -Vec3::Z));
                check_queries(&bvh, &tris, &rays, name);
            }
        }
    }
    assert!(
        TriangleBvh8::new(
            &[one],
            &BuildParams {
                max_leaf_size: 33,
                ..Default::default()
            }
        )
        .is_err()
    );
}

#[test]
fn wide_flat_grid_is_watertight_on_shared_edges() {
    let tris = flat_grid(16, 16);
    let [a, b] = both_kernels(&tris, &TriangleBvh8::params());
    let [c, d] = both_kernels(&tris, &high());
    let [e, f] = both_kernels(&tris, &chosen());
    for bvh in [a, b, c, d, e, f] {
        for j in 1..32 {
            for i in 1..32 {
                let target = Vec3::new(i as f32 * 0.5, j as f32 * 0.5, 0.0);
                for o in [
                    Vec3::new(3.1, -2.7, 9.0),
                    Vec3::new(8.0, 8.0, 3.0),
                    Vec3::new(i as f32 * 0.5, 4.0, -2.0),
                ] {
                    let ray = Ray::new(o, (target - o).normalize());
                    assert!(
                        bvh.any_hit(&ray) && bvh.closest_hit(&ray).is_some(),
                        "{target} from {o}"
                    );
                }
                // Straight down, exactly through vertices and edges (zero direction components).
                let ray = Ray::new(target + Vec3::Z, -Vec3::Z);
                assert!(bvh.closest_hit(&ray).is_some(), "{target} straight down");
            }
        }
    }
}

#[test]
fn wide_bunny_equals_bvh2_and_brute_force() {
    let Some(tris) = bunny() else {
        eprintln!("shared/scenes/stanford-bunny-obj not found; skipped");
        return;
    };
    let bvh2 = TriangleBvh::new(&tris, &BuildParams::default()).unwrap();
    let b = Aabb::from_points(tris.iter().flatten().copied());
    let mut rng = Rng(2);
    let rays: Vec<Ray> = (0..3000)
        .map(|i| {
            let o = if i % 2 == 0 {
                b.center() + 2.0 * b.extent().length() * rng.dir()
            } else {
                b.min + rng.vec(0.0, 1.0) * b.extent()
            };
            let target = b.min + rng.vec(0.0, 1.0) * b.extent();
            Ray::new(o, (target - o).normalize())
        })
        .collect();
    let [w0, w1] = both_kernels(&tris, &TriangleBvh8::params());
    let [w2, w3] = both_kernels(&tris, &high());
    assert!(w2.has_spatial_splits() && w2.reference_count() > tris.len());
    let [w4, w5] = both_kernels(&tris, &chosen());
    for bvh8 in [w0, w1, w2, w3, w4, w5] {
        bvh8.validate(&tris).unwrap();
        assert_eq!(bvh8.bounds(), b);
        assert_eq!(bvh2.bounds(), b);
        check_queries(&bvh8, &tris, &rays[..100], "bunny bvh8");
        let mut hits = 0;
        for ray in &rays {
            let (a, c) = (bvh2.closest_hit(ray), bvh8.closest_hit(ray));
            assert_eq!(
                a.map(|h| h.t.to_bits()),
                c.map(|h| h.t.to_bits()),
                "{ray:?}"
            );
            assert_eq!(bvh2.any_hit(ray), bvh8.any_hit(ray));
            hits += usize::from(a.is_some());
        }
        assert!(hits > 500, "{hits}");
    }
}

/// A closed mesh: an octahedron subdivided `levels` times (each triangle 1 → 4), vertices
/// pushed onto the unit sphere, as a triangle soup.
fn closed_sphere(levels: usize) -> Vec<Triangle> {
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    let mut tris: Vec<Triangle> = vec![
        [x, y, z],
        [y, -x, z],
        [-x, -y, z],
        [-y, x, z],
        [y, x, -z],
        [-x, y, -z],
        [-y, -x, -z],
        [x, -y, -z],
    ];
    for _ in 0..levels {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (
                    (a + b).normalize(),
                    (b + c).normalize(),
                    (c + a).normalize(),
                );
                [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
            })
            .collect();
    }
    tris
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(64), ..ProptestConfig::default() })]

    /// From inside a closed mesh, rays aimed exactly at shared edges and vertices always hit,
    /// through every accelerator and kernel (watertightness survives the BVH's box culling).
    #[test]
    fn closed_mesh_does_not_leak_through_the_bvh(seed in any::<u64>()) {
        let tris = closed_sphere(3);
        let mut rng = Rng(seed);
        let bvh2 = TriangleBvh::new(&tris, &BuildParams::default()).unwrap();
        let mut wide = both_kernels(&tris, &TriangleBvh8::params()).to_vec();
        wide.extend(both_kernels(&tris, &high()));
        wide.extend(both_kernels(&tris, &chosen()));
        for _ in 0..64 {
            let o = 0.5 * rng.vec(-1.0, 1.0);
            let t = tris[rng.below(tris.len() as u64) as usize];
            let e = rng.below(3) as usize;
            let (a, b) = (t[e], t[(e + 1) % 3]);
            for target in [a + rng.f() * (b - a), a] {
                let ray = Ray::new(o, (target - o).normalize());
                prop_assert!(bvh2.closest_hit(&ray).is_some() && bvh2.any_hit(&ray), "bvh2 leaked toward {target}");
                for w in &wide {
                    prop_assert!(w.closest_hit(&ray).is_some() && w.any_hit(&ray), "bvh8 {:?} leaked toward {target}", w.kernel());
                }
            }
        }
    }
}

/// A stack of long diagonal planks, whose boxes are large squares around thin strips: spatial
/// splits duplicate references, the tree validates, answers as brute force, is the same for any
/// thread count, and costs fewer node visits and triangle tests than the object-split tree.
#[test]
fn spatial_splits_cut_long_triangles() {
    let tris = diagonal_planks(150);
    let build = |threads: usize, params: &BuildParams| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| TriangleBvh8::new(&tris, params).unwrap())
    };
    let parallel = BuildParams {
        parallel_threshold: 8,
        ..high()
    };
    let (one, four) = (build(1, &parallel), build(4, &parallel));
    assert_eq!(one.nodes(), four.nodes());
    assert_eq!(one.group_prims(), four.group_prims());
    let fast = build(1, &TriangleBvh8::params());
    let high = build(1, &high());
    assert_eq!(high.triangle_count(), tris.len());
    assert!(
        high.reference_count() > tris.len() && high.reference_count() <= 2 * tris.len(),
        "{} references",
        high.reference_count()
    );
    let mut rng = Rng(11);
    let rays = rays(&mut rng, &tris, 400);
    let (mut visits_fast, mut visits_high) = (0, 0);
    for bvh in [&one, &high] {
        bvh.validate(&tris).unwrap();
        check_queries(bvh, &tris, &rays, "sbvh");
    }
    for ray in &rays {
        let mut c = TraversalCounts::default();
        fast.closest_hit_tallied(ray, &mut c);
        visits_fast += c.nodes + c.prims;
        let mut c = TraversalCounts::default();
        high.closest_hit_tallied(ray, &mut c);
        visits_high += c.nodes + c.prims;
    }
    assert!(
        visits_high < visits_fast,
        "high {visits_high}, fast {visits_fast}"
    );
}

/// Boxes and the BVH2 over triangles have neither spatial splits nor leaves chosen by a
/// collapse: asking for them is an error.
#[test]
fn spatial_splits_need_triangles() {
    let boxes = [Aabb::new(Vec3::ZERO, Vec3::ONE)];
    assert!(Bvh::build(&boxes, &high()).is_err());
    assert!(TriangleBvh::new(&[[Vec3::ZERO, Vec3::X, Vec3::Y]], &high()).is_err());
    assert!(Bvh::build(&boxes, &chosen()).is_err());
    assert!(TriangleBvh::new(&[[Vec3::ZERO, Vec3::X, Vec3::Y]], &chosen()).is_err());
}

/// Where the collapse chooses the leaves, some lanes hold a whole subtree of the BVH2 of
/// leaves of four (two groups), others one of its leaves; bad parameters are errors.
#[test]
fn chosen_leaves_merge_subtrees_and_check_their_parameters() {
    let mut rng = Rng(9);
    let tris = soup(&mut rng, 3000);
    let lanes = |bvh: &TriangleBvh8| {
        let mut groups = [0usize; 9];
        for n in bvh.nodes() {
            for &c in n
                .children
                .iter()
                .filter(|&&c| c != prism_bvh::wide::EMPTY_LANE)
            {
                if c & prism_bvh::wide::LEAF_BIT != 0 {
                    groups[prism_bvh::wide::decode_leaf(c).1 as usize] += 1;
                }
            }
        }
        groups
    };
    let bvh = TriangleBvh8::new(&tris, &chosen()).unwrap();
    bvh.validate(&tris).unwrap();
    let chosen_lanes = lanes(&bvh);
    assert!(
        chosen_lanes[1] > 0 && chosen_lanes[2] > 0,
        "{chosen_lanes:?}"
    );
    assert_eq!(chosen_lanes[3..], [0; 6]);
    let four = BuildParams {
        max_leaf_size: 4,
        ..TriangleBvh8::params()
    };
    let fixed_lanes = lanes(&TriangleBvh8::new(&tris, &four).unwrap());
    assert_eq!(fixed_lanes[2..], [0; 7]);
    for (bvh2_leaf_size, group_cost) in [
        (0, 1.0),
        (9, 1.0),
        (4, 0.0),
        (4, f32::NAN),
        (4, f32::INFINITY),
    ] {
        let bad = BuildParams {
            wide_leaves: WideLeaves::Chosen {
                bvh2_leaf_size,
                group_cost,
            },
            ..TriangleBvh8::params()
        };
        assert!(
            TriangleBvh8::new(&tris, &bad).is_err(),
            "{bvh2_leaf_size} {group_cost}"
        );
    }
}

/// `n` planks (two triangles each), 40 long, 0.1 wide, along the diagonal (1, 1, 0), side by
/// side along (1, −1, 0) in five layers of z.
fn diagonal_planks(n: usize) -> Vec<Triangle> {
    let d = Vec3::new(1.0, 1.0, 0.0).normalize();
    let w = Vec3::new(1.0, -1.0, 0.0).normalize();
    let mut tris: Vec<Triangle> = Vec::new();
    for i in 0..n {
        let o = (i as f32 * 0.2 - 15.0) * w + Vec3::new(0.0, 0.0, (i % 5) as f32 * 0.3);
        tris.push([o - 20.0 * d, o + 20.0 * d, o + 20.0 * d + 0.1 * w]);
        tris.push([o - 20.0 * d, o + 20.0 * d + 0.1 * w, o - 20.0 * d + 0.1 * w]);
    }
    tris
}

/// The fast build gives the same accelerator for any thread count: one thread lays the nodes
/// out directly, more threads build right subtrees into their own arrays and move them behind
/// the left ones; both give the same nodes, groups and triangle order.
#[test]
fn fast_build_is_the_same_for_any_thread_count() {
    let mut rng = Rng(5);
    let tris = soup(&mut rng, 20_000);
    for base in [TriangleBvh8::params(), chosen()] {
        let params = BuildParams {
            parallel_threshold: 64,
            ..base
        };
        let build = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| TriangleBvh8::new(&tris, &params).unwrap())
        };
        let one = build(1);
        one.validate(&tris).unwrap();
        assert!(one.nodes().len() > 100, "{} nodes", one.nodes().len());
        for threads in [2, 3] {
            let many = build(threads);
            assert_eq!(one.nodes(), many.nodes(), "{threads} threads");
            assert_eq!(one.groups(), many.groups(), "{threads} threads");
            assert_eq!(one.group_prims(), many.group_prims(), "{threads} threads");
        }
    }
}

/// The twelve triangles of the axis-aligned box `[lo, hi]`.
fn box_triangles(lo: Vec3, hi: Vec3) -> Vec<Triangle> {
    let corner = |i: usize| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    // Each face as four corner indices in cyclic order.
    let faces = [
        [0, 2, 6, 4],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 1, 3, 2],
        [4, 5, 7, 6],
    ];
    faces
        .iter()
        .flat_map(|f| {
            [
                [corner(f[0]), corner(f[1]), corner(f[2])],
                [corner(f[0]), corner(f[2]), corner(f[3])],
            ]
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(48), ..ProptestConfig::default() })]

    /// Rays leaving a surface, aimed at the box test's error terms (the FMA form's is relative
    /// to `|origin·(1/d)|`, not to the distance): a city of axis-aligned boxes far from the
    /// origin (so node boxes share the faces' planes and `|o·inv|` is large), rays starting
    /// exactly on a face (leaving it) or a few ulps off it (heading towards it), grazing it (a
    /// tiny direction component across it), lying in it (a zero component: the subtract-form
    /// fallback) or axis-parallel; closest and any hit equal brute force for both kernels.
    #[test]
    fn rays_leaving_surfaces_far_from_the_origin_equal_brute_force(
        seed in any::<u64>(),
        base in prop::sample::select(vec![0.0f32, 1.0e3, -1.0e4, 3.0e4]),
    ) {
        let mut rng = Rng(seed);
        let origin = Vec3::new(base, -0.5 * base, 0.25 * base);
        let mut tris = Vec::new();
        for _ in 0..24 {
            let lo = origin + rng.vec(-8.0, 8.0);
            let size = Vec3::new(rng.range(0.05, 3.0), rng.range(0.05, 3.0), rng.range(0.05, 3.0));
            tris.extend(box_triangles(lo, lo + size));
        }
        let mut rays = Vec::new();
        for i in 0..96 {
            let t = tris[rng.below(tris.len() as u64) as usize];
            let (u, v) = (rng.f() * 0.5, rng.f() * 0.5);
            // On the face: the face's constant coordinate is exact.
            let mut o = t[0] + u * (t[1] - t[0]) + v * (t[2] - t[0]);
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            let k = n.abs().max_position();
            let ulps = (i % 9) as i32 - 4;
            for _ in 0..ulps.abs() {
                o[k] = if ulps > 0 { o[k].next_up() } else { o[k].next_down() };
            }
            let mut d = rng.dir();
            match i % 6 {
                // Grazing: a tiny component across the face.
                0 => d[k] = 1.0e-6 * d[k].signum(),
                // In the face's plane.
                1 => d[k] = 0.0,
                // Axis-parallel, along the face's normal or along the face.
                2 => {
                    d = Vec3::ZERO;
                    d[(k + i / 6) % 3] = if rng.f() < 0.5 { 1.0 } else { -1.0 };
                }
                _ => {}
            }
            // An origin off the face heads towards its plane (or along it): one leaving it
            // from behind misses the face's box, while the watertight kernel's `t`, whose
            // error is relative to the vertices' depths, not to `t`, can still report a hit
            // at a tiny `t` (a hole of the triangle kernel, not of the box test; see the
            // crate README, fourth round).
            if d[k] * ulps as f32 > 0.0 {
                d[k] = -d[k];
            }
            let ray = if i % 4 == 3 { Ray::segment(o, d, rng.range(0.0, 10.0)) } else { Ray::new(o, d) };
            rays.push(ray);
        }
        for p in [TriangleBvh8::params(), high(), chosen()] {
            for bvh in both_kernels(&tris, &p) {
                check_queries(&bvh, &tris, &rays, &format!("bvh8 {:?} base {base}", bvh.kernel()));
            }
        }
    }
}

/// The exact distance of `ray` to the triangle (Möller–Trumbore in `f64`, whose error here is
/// ~10⁻¹⁵ against the gaps of ~10⁻⁵ this is used to order), `None` when the exact ray misses.
fn exact_t(ray: &Ray, [a, b, c]: Triangle) -> Option<f64> {
    let f = |v: Vec3| [f64::from(v.x), f64::from(v.y), f64::from(v.z)];
    let sub = |p: [f64; 3], q: [f64; 3]| [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    let dot = |p: [f64; 3], q: [f64; 3]| p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
    let cross = |p: [f64; 3], q: [f64; 3]| {
        [
            p[1] * q[2] - p[2] * q[1],
            p[2] * q[0] - p[0] * q[2],
            p[0] * q[1] - p[1] * q[0],
        ]
    };
    let (o, d) = (f(ray.origin), f(ray.dir));
    let (e1, e2) = (sub(f(b), f(a)), sub(f(c), f(a)));
    let p = cross(d, e2);
    let det = dot(e1, p);
    let s = sub(o, f(a));
    let (u, q) = (dot(s, p) / det, cross(s, e1));
    let v = dot(d, q) / det;
    let t = dot(e2, q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t)
}

/// The precision hole of the crate README (fourth round) on the ray that found it: Sponza
/// interior diffuse ray 175 521 meets a fold of two slivers sharing an edge 11.7 long. The
/// watertight kernel's `t` for sliver 0 is 0.873 031 (exact 0.873 129; a grazing hit's `t` is
/// a weighted mean of the vertices' depths along the dominant axis, so its error lies along
/// the ray and can put the hit point outside the sliver's own box), below its `t` for sliver 1
/// (0.873 081; exact 0.873 061). Brute force therefore reports sliver 0, while a BVH whose
/// boxes part the two culls sliver 0's box, entered after sliver 1's hit, and reports sliver
/// 1 — the triangle the exact ray meets first. The box test is conservative for the exact
/// ray (`raybox.rs`); where it parts from brute force, it is on the exact geometry's side.
#[test]
fn a_grazing_sliver_outside_its_box_leaves_the_exact_nearest_hit() {
    let v = Vec3::new;
    let tris: Vec<Triangle> = vec![
        [
            v(0.00724, 5.863_311, -3.27851),
            v(0.00724, 5.873_311, -3.27051),
            v(11.67924, 5.873_311, -3.27051),
        ],
        [
            v(11.66724, 5.880_811, -3.25851),
            v(11.67924, 5.873_311, -3.27051),
            v(0.00724, 5.873_311, -3.27051),
        ],
    ];
    let ray = Ray::new(
        v(10.676996, 6.351_535_3, -2.775_729),
        v(-0.615_490_3, -0.547_743_5, -0.5667),
    );
    let exact = [
        exact_t(&ray, tris[0]).unwrap(),
        exact_t(&ray, tris[1]).unwrap(),
    ];
    assert!(exact[1] < exact[0], "{exact:?}");
    let brute = prism_bvh::brute_force_closest(&tris, &ray).unwrap();
    assert_eq!(
        brute.prim, 0,
        "the kernel's rounding orders the slivers the other way"
    );
    for p in params_variants() {
        for bvh in both_kernels(&tris, &p) {
            bvh.validate(&tris).unwrap();
            let hit = bvh.closest_hit(&ray).unwrap();
            let one_leaf = bvh.nodes().len() == 1 && bvh.groups().len() == 1;
            // In one group both slivers are tested and the kernel's order decides, as in
            // brute force; parted, the BVH reports the exact nearest.
            let expected = if one_leaf { 0 } else { 1 };
            assert_eq!(hit.prim, expected, "{:?} {p:?}", bvh.kernel());
            assert!(bvh.any_hit(&ray));
        }
    }
}

/// A tree large enough that the traversals prefetch the nodes they enter (more than 2 MiB of
/// nodes, `packet8::PREFETCH_ABOVE`): a rippled grid of 288 800 triangles. Its one-ray
/// closest hits are the BVH2's, and its packets answer as its single rays.
#[test]
fn a_tree_that_prefetches_answers_as_the_bvh2() {
    let n = 380;
    let at = |i: usize, j: usize| {
        let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
        Vec3::new(x, y, 0.02 * (40.0 * x).sin() * (33.0 * y).cos())
    };
    let mut tris = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for j in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    let bvh8 = TriangleBvh8::new(&tris, &TriangleBvh8::params()).unwrap();
    let bvh2 = TriangleBvh::new(&tris, &BuildParams::default()).unwrap();
    let node_bytes = bvh8.nodes().len() * size_of_val(&bvh8.nodes()[0]);
    assert!(node_bytes > 2 << 20, "{node_bytes} bytes of nodes");
    let mut rng = Rng(17);
    let eye = Vec3::new(0.5, -0.4, 0.6);
    // Camera rays in 4 × 4 tiles, then rays from points on the grid in random directions.
    let mut rays: Vec<Ray> = (0..512)
        .map(|k| {
            let (tile, i) = (k / 16, k % 16);
            let x = (tile % 8 * 4 + i % 4) as f32 / 32.0;
            let y = (tile / 8 * 4 + i / 4) as f32 / 16.0;
            Ray::new(eye, (Vec3::new(x, y, 0.0) - eye).normalize())
        })
        .collect();
    rays.extend((0..512).map(|_| {
        let o = at(rng.below(n as u64) as usize, rng.below(n as u64) as usize) + Vec3::Z * 0.05;
        Ray::new(o, rng.vec(-1.0, 1.0).normalize())
    }));
    for ray in &rays {
        let (a, b) = (bvh2.closest_hit(ray), bvh8.closest_hit(ray));
        assert_eq!(
            a.map(|h| h.t.to_bits()),
            b.map(|h| h.t.to_bits()),
            "{ray:?}"
        );
        assert_eq!(bvh2.any_hit(ray), bvh8.any_hit(ray), "{ray:?}");
    }
    let mut hit_count = 0;
    for packet in rays.chunks(16) {
        let mut hits = [None; 16];
        bvh8.closest_hit_packet(packet, &mut hits);
        let occluded = bvh8.any_hit_packet(packet);
        for (i, (ray, got)) in packet.iter().zip(hits).enumerate() {
            let want = bvh8.closest_hit(ray);
            assert_eq!(
                got.map(|h| h.t.to_bits()),
                want.map(|h| h.t.to_bits()),
                "{ray:?}"
            );
            assert_eq!(occluded >> i & 1 == 1, bvh8.any_hit(ray), "{ray:?}");
            hit_count += usize::from(got.is_some());
        }
    }
    // Every camera ray hits the grid; the test is not vacuous.
    assert!(hit_count >= 512, "{hit_count} hits");
}
