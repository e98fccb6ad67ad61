//! Debug views against values known by construction.

mod common;

use common::*;
use prism_core::*;

/// A diffuse ball of radius 1 at the origin seen from +Z at distance 4, a mirror ball beside
/// it, one point light behind the camera.
fn scene() -> prism_cpu::CpuCore {
    let view = View::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 1.2).unwrap();
    core_with(
        &[
            diffuse(Rgb::new(0.8, 0.4, 0.2)),
            Material::Mirror {
                roughness: 0.0,
                tint: Rgb::new(0.9, 0.9, 0.5),
            },
        ],
        &[
            sphere(Vec3::ZERO, 1.0, 0),
            sphere(Vec3::new(2.6, 0.0, 0.0), 1.0, 1),
        ],
        &[Light::Point {
            position: Vec3::new(0.0, 0.0, 10.0),
            intensity: Rgb::splat(50.0),
        }],
        Rgb::BLACK,
        view,
    )
}

fn render_view(kind: IntegratorKind) -> FrameBuffer {
    let mut core = scene();
    let mut fb = FrameBuffer::new(41, 41).unwrap();
    let settings = RenderSettings {
        integrator: kind,
        ..RenderSettings::default()
    };
    core.render(&settings, &mut fb, &NoProgress).unwrap();
    fb
}

#[test]
fn normals_albedo_and_depth_at_the_centre_of_a_ball() {
    let n = render_view(IntegratorKind::Normals).pixel(20, 20);
    assert!(
        (Vec3::new(n.r, n.g, n.b) - Vec3::Z).length() < 1e-3,
        "{n:?}"
    );
    let a = render_view(IntegratorKind::Albedo).pixel(20, 20);
    assert_eq!(a, Rgb::new(0.8, 0.4, 0.2));
    let d = render_view(IntegratorKind::Depth).pixel(20, 20);
    assert!((d.r - 3.0).abs() < 1e-4 && d.r == d.g, "{d:?}");
    // Corners miss: black in every first-hit view.
    for k in [
        IntegratorKind::Normals,
        IntegratorKind::Albedo,
        IntegratorKind::Depth,
    ] {
        assert_eq!(render_view(k).pixel(0, 0), Rgb::BLACK, "{k:?}");
    }
}

#[test]
fn ray_counts_and_recursion_depth_per_pixel() {
    let all = render_view(IntegratorKind::Rays(None));
    let shadow = render_view(IntegratorKind::Rays(Some(RayKind::Shadow)));
    let primary = render_view(IntegratorKind::Rays(Some(RayKind::Primary)));
    let reflection = render_view(IntegratorKind::Rays(Some(RayKind::Reflection)));
    let depth = render_view(IntegratorKind::RecursionDepth);
    // The diffuse ball: a camera ray and one shadow ray.
    assert_eq!(all.pixel(20, 20), Rgb::splat(2.0));
    assert_eq!(shadow.pixel(20, 20), Rgb::splat(1.0));
    assert_eq!(depth.pixel(20, 20), Rgb::splat(0.0));
    // A miss: only the camera ray.
    assert_eq!(all.pixel(0, 0), Rgb::splat(1.0));
    assert_eq!(primary.pixel(0, 0), Rgb::splat(1.0));
    // Some pixel sees the mirror ball: a reflection ray, recursion level ≥ 1.
    let mirrored = (0..41)
        .flat_map(|y| (0..41).map(move |x| (x, y)))
        .find(|&(x, y)| reflection.pixel(x, y).r >= 1.0)
        .expect("the mirror ball is in view");
    assert!(depth.pixel(mirrored.0, mirrored.1).r >= 1.0);
    let total = |fb: &FrameBuffer| fb.to_rgb().iter().map(|p| p.r as f64).sum::<f64>();
    let kinds: f64 = [
        RayKind::Primary,
        RayKind::Shadow,
        RayKind::Reflection,
        RayKind::Refraction,
    ]
    .into_iter()
    .map(|k| total(&render_view(IntegratorKind::Rays(Some(k)))))
    .sum();
    assert_eq!(kinds, total(&all), "the kinds add up to all rays");
}

#[test]
fn debug_views_leave_the_whitted_image_alone_and_count_rays() {
    let mut core = scene();
    let mut fb = FrameBuffer::new(41, 41).unwrap();
    let settings = RenderSettings {
        integrator: IntegratorKind::Rays(None),
        ..RenderSettings::default()
    };
    core.render(&settings, &mut fb, &NoProgress).unwrap();
    let stats = core.stats();
    let sum: f64 = fb.to_rgb().iter().map(|p| p.r as f64).sum();
    assert_eq!(stats.rays.total() as f64, sum);
    let w = render(&mut core, 41, 41, 1, 0);
    let again = render(&mut core, 41, 41, 1, 0);
    assert_eq!(w, again);
}

/// The bvh-cost view, counted by hand: the scene's TLAS is a root over two leaves (one ball
/// each, leaves of one item). The centre ray enters the root (1), misses the mirror ball's box,
/// enters the diffuse ball's leaf (1) and tests the ball (1): 3. A corner ray misses the
/// root's box: 1.
#[test]
fn bvh_cost_of_shapes_by_hand() {
    let cost = render_view(IntegratorKind::BvhCost);
    assert_eq!(cost.pixel(20, 20), Rgb::splat(3.0));
    assert_eq!(cost.pixel(0, 0), Rgb::splat(1.0));
}

/// The bvh-cost view over meshes: one instance of a one-triangle mesh costs the TLAS root
/// (a leaf, 1), the BLAS root node (1) and the triangle (1); the centre ray through a finely
/// subdivided ball costs more than through a coarse one.
#[test]
fn bvh_cost_of_meshes() {
    let view = View::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 1.2).unwrap();
    let cost_of = |verts: &[[f32; 4]], tris: &[CoreTri]| {
        let mut core = core_with(&[diffuse(Rgb::WHITE)], &[], &[], Rgb::BLACK, view);
        core.set_mesh(0, verts, tris).unwrap();
        core.set_instances(&[Instance {
            mesh: 0,
            world_from_object: Mat4::IDENTITY,
        }])
        .unwrap();
        let mut fb = FrameBuffer::new(41, 41).unwrap();
        let settings = RenderSettings {
            integrator: IntegratorKind::BvhCost,
            ..RenderSettings::default()
        };
        core.render(&settings, &mut fb, &NoProgress).unwrap();
        fb
    };
    let tri = CoreTri {
        tangents: [[0.0; 4]; 3],
        normals: [[0.0, 0.0, 1.0]; 3],
        uvs: [[0.0; 2]; 3],
        material: 0,
    };
    let verts = [
        [-1.0, -1.0, 0.0, 1.0],
        [1.0, -1.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 1.0],
    ];
    let one = cost_of(&verts, &[tri]);
    assert_eq!(one.pixel(20, 20), Rgb::splat(3.0));
    assert_eq!(one.pixel(0, 0), Rgb::splat(1.0), "misses the TLAS root");
    let (cv, ct) = icosphere(1, 1.0, Vec3::ZERO);
    let (fv, ft) = icosphere(5, 1.0, Vec3::ZERO);
    let (coarse, fine) = (
        cost_of(&cv, &ct).pixel(20, 20),
        cost_of(&fv, &ft).pixel(20, 20),
    );
    assert!(fine.r > coarse.r && coarse.r > 3.0, "{coarse:?} {fine:?}");
}
