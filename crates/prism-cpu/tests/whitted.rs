//! The Whitted integrator against answers known in closed form.

mod common;

use common::*;
use prism_core::*;
use prism_cpu::CpuCore;
use std::f32::consts::PI;

fn rel(a: f32, b: f32) -> f32 {
    (a - b).abs() / b.abs().max(1e-30)
}

/// A camera looking straight down at the plane y = 0 from height `h`.
fn top_view(h: f32, fov_deg: f32) -> View {
    View::look_at(
        Vec3::new(0.0, h, 0.0),
        Vec3::ZERO,
        Vec3::NEG_Z,
        fov_deg.to_radians(),
    )
    .unwrap()
}

#[test]
fn diffuse_plane_under_a_point_light_matches_the_closed_form() {
    let rho = Rgb::new(0.8, 0.5, 0.2);
    let light_pos = Vec3::new(0.7, 2.0, -0.4);
    let intensity = Rgb::new(10.0, 20.0, 30.0);
    let plane = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 0,
    };
    let view = top_view(3.0, 60.0);
    let mut core = core_with(
        &[diffuse(rho)],
        &[plane],
        &[Light::Point {
            position: light_pos,
            intensity,
        }],
        Rgb::BLACK,
        view,
    );
    let (w, h) = (48u32, 32u32);
    let fb = render(&mut core, w, h, 1, 0);
    let cam = prism_cpu::camera::Camera::new(&view, w, h);
    let mut worst = 0.0f32;
    for y in 0..h {
        for x in 0..w {
            let ray = cam.ray(prism_math::Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            let t = -ray.origin.y / ray.dir.y;
            let p = ray.at(t);
            let to = light_pos - p;
            let d2 = to.length_squared();
            let cos = to.normalize().y;
            let expected = rho * (1.0 / PI) * intensity * (cos / d2);
            let got = fb.pixel(x, y);
            for (g, e) in got.to_array().iter().zip(expected.to_array()) {
                worst = worst.max(rel(*g, e));
            }
        }
    }
    assert!(worst < 1e-4, "worst relative error {worst}");
}

#[test]
fn directional_and_spot_lights_follow_gltf_semantics() {
    let rho = Rgb::splat(0.5);
    let plane = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 0,
    };
    let dir = Vec3::new(0.3, -1.0, 0.2).normalize();
    let e = Rgb::splat(3.0);
    let mut core = core_with(
        &[diffuse(rho)],
        &[plane],
        &[Light::Directional {
            direction: dir,
            irradiance: e,
        }],
        Rgb::BLACK,
        top_view(2.0, 30.0),
    );
    let fb = render(&mut core, 8, 8, 1, 0);
    let expected = 0.5 / PI * 3.0 * (-dir.y);
    assert!(rel(fb.pixel(3, 3).r, expected) < 1e-5);

    // A spot straight above the centre: full intensity inside the inner cone, none outside.
    let spot = Light::Spot {
        position: Vec3::new(0.0, 1.0, 0.0),
        direction: Vec3::NEG_Y,
        intensity: Rgb::splat(4.0),
        inner_cone: 0.1,
        outer_cone: 0.2,
    };
    let mut core = core_with(
        &[diffuse(rho)],
        &[plane],
        &[spot],
        Rgb::BLACK,
        top_view(2.0, 90.0),
    );
    let fb = render(&mut core, 65, 65, 1, 0);
    // The centre pixel's ray hits (almost) the point under the light: E = I/1², cos = 1.
    assert!(rel(fb.pixel(32, 32).r, 0.5 / PI * 4.0) < 1e-3);
    assert_eq!(fb.pixel(0, 32), Rgb::BLACK);
}

#[test]
fn shadow_rays_are_blocked_by_any_geometry() {
    let plane = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 0,
    };
    let glass = Material::Dielectric {
        roughness: 0.0,
        ior: 1.5,
        absorption: Rgb::BLACK,
    };
    let blocker = sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 1);
    let light = Light::Point {
        position: Vec3::new(0.0, 2.0, 0.0),
        intensity: Rgb::splat(10.0),
    };
    let view = View::look_at(Vec3::new(0.0, 0.6, 1.5), Vec3::ZERO, Vec3::Y, 0.3).unwrap();
    let mut core = core_with(
        &[diffuse(Rgb::WHITE), glass],
        &[plane, blocker],
        &[light],
        Rgb::BLACK,
        view,
    );
    let fb = render(&mut core, 9, 9, 1, 0);
    // The centre pixel sees the floor straight under the glass sphere: in its shadow.
    assert_eq!(fb.pixel(4, 4), Rgb::BLACK);
}

#[test]
fn empty_scene_shows_exactly_the_background() {
    let bg = Rgb::new(0.25, 0.5, 0.75);
    let mut core = core_with(&[], &[], &[], bg, top_view(1.0, 45.0));
    let fb = render(&mut core, 7, 5, 3, 0);
    assert!(fb.to_rgb().iter().all(|&c| c == bg));
}

/// A camera looking at a shape that fills the view, under a white environment.
fn furnace(material: Material, geometry: ShapeGeometry, eye: Vec3) -> Rgb {
    let view = View::look_at(eye, Vec3::ZERO, Vec3::Y, 0.05).unwrap();
    let mut core = core_with(
        &[material],
        &[Shape {
            geometry,
            material: 0,
        }],
        &[],
        Rgb::WHITE,
        view,
    );
    render(&mut core, 1, 1, 1, 0).pixel(0, 0)
}

#[test]
fn mirror_tints_and_partial_specular_mixes_as_the_lecture_says() {
    let ball = ShapeGeometry::Sphere {
        center: Vec3::ZERO,
        radius: 1.0,
    };
    let eye = Vec3::new(0.0, 0.0, 5.0);
    let tint = Rgb::new(0.9, 0.5, 0.1);
    assert_eq!(
        furnace(
            Material::Mirror {
                roughness: 0.0,
                tint
            },
            ball,
            eye
        ),
        tint
    );
    let rho = Rgb::new(0.8, 0.6, 0.4);
    let s = 0.25;
    // No lights: only the mirrored part, s · ρ · L_env.
    let l = furnace(
        Material::PartialSpecular {
            roughness: 0.0,
            albedo: Albedo::Constant(rho),
            specularity: s,
            metallic_roughness: None,
        },
        ball,
        eye,
    );
    assert!(
        (l.r - s * rho.r).abs() < 1e-6 && (l.b - s * rho.b).abs() < 1e-6,
        "{l:?}"
    );
}

#[test]
fn glass_slab_conserves_energy_and_absorbs_by_beer_over_the_true_distance() {
    // A box of thickness 0.5 seen head-on (normal incidence) in a white furnace:
    // L = R + T·a·T / (1 − R·a) with a = exp(−σ d), R = ((n−1)/(n+1))², T = 1 − R.
    let slab = ShapeGeometry::Box {
        min: Vec3::new(-1.0, -1.0, -0.25),
        max: Vec3::new(1.0, 1.0, 0.25),
    };
    let eye = Vec3::new(0.0, 0.0, 4.0);
    let clear = furnace(
        Material::Dielectric {
            roughness: 0.0,
            ior: 1.5,
            absorption: Rgb::BLACK,
        },
        slab,
        eye,
    );
    assert!(
        (clear.g - 1.0).abs() < 1e-3,
        "a clear dielectric neither gains nor loses: {clear:?}"
    );
    let sigma = Rgb::new(0.2, 1.0, 3.0);
    let l = furnace(
        Material::Dielectric {
            roughness: 0.0,
            ior: 1.5,
            absorption: sigma,
        },
        slab,
        eye,
    );
    let r = 0.04f32;
    for (got, s) in l.to_array().iter().zip(sigma.to_array()) {
        let a = (-s * 0.5).exp();
        let expected = r + (1.0 - r) * a * (1.0 - r) / (1.0 - r * a);
        assert!((got - expected).abs() < 2e-3, "σ={s}: {got} vs {expected}");
    }
}

/// A floor, a glass and a mirror sphere under a point light: every kind of Whitted ray.
fn glass_and_mirror_core() -> CpuCore {
    let materials = [
        diffuse(Rgb::new(0.7, 0.7, 0.7)),
        Material::Dielectric {
            roughness: 0.0,
            ior: 1.5,
            absorption: Rgb::new(0.5, 0.1, 0.0),
        },
        Material::Mirror {
            roughness: 0.0,
            tint: Rgb::splat(0.9),
        },
    ];
    let shapes = [
        Shape {
            geometry: ShapeGeometry::Plane {
                point: Vec3::ZERO,
                normal: Vec3::Y,
            },
            material: 0,
        },
        sphere(Vec3::new(0.0, 0.5, 0.0), 0.5, 1),
        sphere(Vec3::new(1.0, 0.5, -1.0), 0.5, 2),
    ];
    let lights = [Light::Point {
        position: Vec3::new(2.0, 4.0, 3.0),
        intensity: Rgb::splat(30.0),
    }];
    let view = View::look_at(
        Vec3::new(0.0, 1.0, 4.0),
        Vec3::new(0.3, 0.4, 0.0),
        Vec3::Y,
        0.8,
    )
    .unwrap();
    core_with(&materials, &shapes, &lights, Rgb::splat(0.1), view)
}

#[test]
fn image_is_identical_for_any_thread_count() {
    let mut a = glass_and_mirror_core();
    let one = render(&mut a, 67, 41, 4, 1);
    let two = render(&mut a, 67, 41, 4, 2);
    let three = render(&mut a, 67, 41, 4, 3);
    assert_eq!(one, two);
    assert_eq!(one, three);
}

/// The workers' buffers a core keeps from pass to pass (filled by earlier passes of other
/// sizes, sample counts and thread counts) change nothing: a later pass equals a fresh core's.
#[test]
fn kept_worker_buffers_change_nothing() {
    let mut kept = glass_and_mirror_core();
    render(&mut kept, 301, 7, 3, 2);
    render(&mut kept, 13, 29, 1, 3);
    let again = render(&mut kept, 67, 41, 2, 2);
    let fresh = render(&mut glass_and_mirror_core(), 67, 41, 2, 2);
    assert_eq!(again, fresh);
}

/// A pass into a cleared frame buffer (its sums left stale, overwritten by the pass) gives the
/// same sums bit for bit as one into a new buffer, for each way a pass writes its pixels.
#[test]
fn a_cleared_frame_renders_as_a_new_one() {
    let mut core = glass_and_mirror_core();
    for (integrator, spp) in [
        (IntegratorKind::Whitted, 1),
        (IntegratorKind::Whitted, 2),
        (IntegratorKind::Cook, 1),
        (IntegratorKind::Cook, 2),
        (IntegratorKind::Normals, 1),
        (IntegratorKind::Normals, 2),
    ] {
        let settings = RenderSettings {
            spp,
            jitter: true,
            threads: 1,
            integrator,
            ..RenderSettings::default()
        };
        let mut fresh = FrameBuffer::new(23, 17).unwrap();
        core.render(&settings, &mut fresh, &NoProgress).unwrap();
        let mut cleared = FrameBuffer::new(23, 17).unwrap();
        for _ in 0..2 {
            core.render(&settings, &mut cleared, &NoProgress).unwrap();
        }
        cleared.clear();
        core.render(&settings, &mut cleared, &NoProgress).unwrap();
        assert_eq!(cleared.samples_per_pixel(), spp);
        assert_eq!(
            cleared.sums_mut(),
            fresh.sums_mut(),
            "{integrator:?} at {spp} spp"
        );
    }
}

#[test]
fn core_copies_what_it_receives() {
    let (mut verts, mut tris) = icosphere(1, 0.5, Vec3::new(0.0, 0.5, 0.0));
    let mut materials = vec![diffuse(Rgb::new(0.6, 0.3, 0.2))];
    let mut lights = vec![Light::Point {
        position: Vec3::new(1.0, 3.0, 2.0),
        intensity: Rgb::splat(20.0),
    }];
    let mut shapes = vec![Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 0,
    }];
    let mut instances = vec![Instance {
        mesh: 0,
        world_from_object: Mat4::IDENTITY,
    }];
    let view = View::look_at(
        Vec3::new(0.0, 1.0, 3.0),
        Vec3::new(0.0, 0.4, 0.0),
        Vec3::Y,
        0.7,
    )
    .unwrap();

    let upload = |core: &mut CpuCore,
                  v: &[[f32; 4]],
                  t: &[CoreTri],
                  m: &[Material],
                  l: &[Light],
                  s: &[Shape],
                  i: &[Instance]| {
        core.set_mesh(0, v, t).unwrap();
        core.set_materials(m).unwrap();
        core.set_lights(l).unwrap();
        core.set_shapes(s).unwrap();
        core.set_instances(i).unwrap();
        core.set_view(&view).unwrap();
    };
    let mut reference = CpuCore::new();
    upload(
        &mut reference,
        &verts,
        &tris,
        &materials,
        &lights,
        &shapes,
        &instances,
    );
    let expected = render(&mut reference, 40, 30, 1, 0);

    let mut core = CpuCore::new();
    upload(
        &mut core, &verts, &tris, &materials, &lights, &shapes, &instances,
    );
    // The caller scribbles over every buffer it handed in, then frees them.
    verts.iter_mut().for_each(|v| *v = [f32::NAN; 4]);
    tris.iter_mut().for_each(|t| t.material = 99);
    materials[0] = diffuse(Rgb::new(1.0, 0.0, 1.0));
    lights[0] = Light::Point {
        position: Vec3::ZERO,
        intensity: Rgb::splat(1e6),
    };
    shapes.clear();
    instances[0].mesh = 7;
    drop((verts, tris, materials, lights, shapes, instances));
    assert_eq!(render(&mut core, 40, 30, 1, 0), expected);
}

#[test]
fn closed_mesh_does_not_leak_light_through_shared_edges() {
    // From inside a closed triangle mesh, every camera ray must hit it: a pixel that sees the
    // white environment found a crack between triangles.
    let (verts, tris) = icosphere(3, 1.0, Vec3::ZERO);
    let mut core = CpuCore::new();
    core.set_materials(&[diffuse(Rgb::BLACK)]).unwrap();
    core.set_mesh(0, &verts, &tris).unwrap();
    core.set_instances(&[Instance {
        mesh: 0,
        world_from_object: Mat4::IDENTITY,
    }])
    .unwrap();
    core.set_environment(&Environment::Constant(Rgb::WHITE))
        .unwrap();
    for (i, target) in [
        Vec3::X,
        Vec3::new(0.3, 0.7, -0.2),
        Vec3::new(-0.5, -0.5, 0.5),
    ]
    .iter()
    .enumerate()
    {
        let eye = Vec3::new(0.01 * i as f32, 0.02, -0.03);
        core.set_view(&View::look_at(eye, *target, Vec3::Y, 2.5).unwrap())
            .unwrap();
        let fb = render(&mut core, 160, 120, 1, 0);
        let leaks = fb.to_rgb().iter().filter(|c| !c.is_black()).count();
        assert_eq!(leaks, 0, "{leaks} rays slipped through the mesh");
    }
}

#[test]
fn statistics_count_rays_by_kind_and_depth() {
    let glass = Material::Dielectric {
        roughness: 0.0,
        ior: 1.5,
        absorption: Rgb::BLACK,
    };
    let view = View::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 0.05).unwrap();
    let lights = [Light::Point {
        position: Vec3::new(0.0, 5.0, 5.0),
        intensity: Rgb::splat(1.0),
    }];
    let mut core = core_with(
        &[glass],
        &[sphere(Vec3::ZERO, 1.0, 0)],
        &lights,
        Rgb::WHITE,
        view,
    );
    render(&mut core, 2, 2, 1, 0);
    let s = core.stats();
    assert_eq!(s.rays.primary, 4);
    assert_eq!(s.rays.shadow, 0, "a dielectric takes no direct light");
    assert!(s.rays.reflection >= 4 && s.rays.refraction >= 8, "{s:?}");
    assert!(s.max_depth_reached >= 2 && s.max_depth_reached <= 8);
    assert!(
        s.rays_cut_by_weight > 0,
        "weak internal reflections are cut: {s:?}"
    );
    let mut shallow = RenderSettings {
        max_depth: 1,
        ..RenderSettings::default()
    };
    let mut fb = FrameBuffer::new(2, 2).unwrap();
    core.render(&shallow, &mut fb, &NoProgress).unwrap();
    assert_eq!(core.stats().max_depth_reached, 1);
    assert!(core.stats().rays_cut_by_depth > 0);
    shallow.max_depth = 0;
    core.render(&shallow, &mut fb, &NoProgress).unwrap();
    assert_eq!(core.stats().rays.total(), 4);
}

#[test]
fn bad_references_are_errors_not_panics() {
    let mut core = CpuCore::new();
    core.set_shapes(&[sphere(Vec3::ZERO, 1.0, 3)]).unwrap();
    core.set_view(&top_view(2.0, 40.0)).unwrap();
    let mut fb = FrameBuffer::new(4, 4).unwrap();
    let err = core
        .render(&RenderSettings::default(), &mut fb, &NoProgress)
        .unwrap_err();
    assert!(
        matches!(err, CoreError::MaterialOutOfRange { material: 3, .. }),
        "{err}"
    );
    assert!(core.set_mesh(5, &[], &[]).is_err());
    assert!(
        core.set_mesh(0, &[[0.0; 4]; 2], &[CoreTri::default()])
            .is_err()
    );
    assert!(
        core.set_mesh(0, &[[f32::NAN, 0.0, 0.0, 1.0]; 3], &[CoreTri::default()])
            .is_err()
    );
    assert!(core.set_shapes(&[sphere(Vec3::ZERO, -1.0, 0)]).is_err());
    core.set_instances(&[Instance {
        mesh: 2,
        world_from_object: Mat4::IDENTITY,
    }])
    .unwrap();
    assert!(
        core.render(&RenderSettings::default(), &mut fb, &NoProgress)
            .is_err()
    );
}

#[test]
fn degenerate_lenses_are_refused() {
    let mut core = CpuCore::new();
    let view = top_view(2.0, 40.0);
    assert!(core.set_view(&view.with_lens(-0.1, 1.0)).is_err());
    assert!(core.set_view(&view.with_lens(0.1, 0.0)).is_err());
    assert!(core.set_view(&view.with_lens(f32::NAN, 1.0)).is_err());
    assert!(core.set_view(&view.with_lens(0.1, 2.0)).is_ok());
}
