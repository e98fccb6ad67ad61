//! Motion over the shutter: moving shapes, instances and the camera are where their keys put
//! them at each ray's instant, so sampling the shutter smears them over exactly their path.

mod common;

use common::*;
use prism_core::*;
use prism_cpu::CpuCore;
use prism_cpu::accel::{MeshAccel, MotionParams, SceneAccel};
use prism_cpu::camera::Camera;
use prism_cpu::world::{InstanceShading, World, tri_shading};
use prism_math::{Mat3, Quat, Ray, Vec2};
use std::sync::Arc;

fn key(time: f32, translation: Vec3, rotation: Quat, scale: Vec3) -> TransformKey {
    TransformKey {
        time,
        translation,
        rotation,
        scale,
    }
}

fn slide(target: MotionTarget, from: Vec3, to: Vec3) -> Motion {
    Motion {
        target,
        keys: vec![
            key(0.0, from, Quat::IDENTITY, Vec3::ONE),
            key(1.0, to, Quat::IDENTITY, Vec3::ONE),
        ],
    }
}

/// A sphere of radius r = 0.5 moving D = 3 along x over the shutter [0, 1], seen by parallel
/// rays through the centres of 0.05-wide pixels along its path, each pixel sampling 2000
/// instants evenly over the shutter. The fraction of instants a pixel at x sees the sphere
/// is |{t : |x − D·t| < r}| / 1: a ramp over [−r, r], a plateau of 2r/D over [r, D − r] and a
/// ramp down over [D − r, D + r]. So the smear spans exactly D + 2r, the travel plus the
/// diameter.
#[test]
fn a_sphere_moving_across_the_shutter_smears_over_exactly_the_distance_it_travels() {
    let (r, d, pixel) = (0.5f32, 3.0f32, 0.05f32);
    let accel = SceneAccel::build_moving(
        &[],
        vec![ShapeGeometry::Sphere {
            center: Vec3::ZERO,
            radius: r,
        }],
        &[slide(
            MotionTarget::Shape(0),
            Vec3::ZERO,
            Vec3::new(d, 0.0, 0.0),
        )],
        [0.0, 1.0],
        MotionParams::default(),
    )
    .unwrap();
    let times = 2000;
    let x0 = -1.0f32;
    let coverage: Vec<f32> = (0..100)
        .map(|i| {
            let x = x0 + pixel * (i as f32 + 0.5);
            let seen = (0..times)
                .filter(|&k| {
                    let t = (k as f32 + 0.5) / times as f32;
                    let ray = Ray::new(Vec3::new(x, 0.0, 5.0), Vec3::NEG_Z).at_time(t);
                    accel.closest_hit(&ray).is_some()
                })
                .count();
            seen as f32 / times as f32
        })
        .collect();
    let centre = |i: usize| x0 + pixel * (i as f32 + 0.5);
    let first = coverage.iter().position(|&c| c > 0.0).unwrap();
    let last = coverage.iter().rposition(|&c| c > 0.0).unwrap();
    assert!(
        (centre(first) - -r).abs() <= pixel,
        "smear starts at {}",
        centre(first)
    );
    assert!(
        (centre(last) - (d + r)).abs() <= pixel,
        "smear ends at {}",
        centre(last)
    );
    let plateau = 2.0 * r / d;
    let flat: Vec<usize> = (0..coverage.len())
        .filter(|&i| (coverage[i] - plateau).abs() < 0.002)
        .collect();
    let (p0, p1) = (flat[0], flat[flat.len() - 1]);
    assert_eq!(p1 - p0 + 1, flat.len(), "one plateau");
    assert!(
        (centre(p0) - r).abs() <= pixel,
        "plateau starts at {}",
        centre(p0)
    );
    assert!(
        (centre(p1) - (d - r)).abs() <= pixel,
        "plateau ends at {}",
        centre(p1)
    );
    // Ramps: coverage rises linearly by 1/D per unit x (each pixel sees the sphere for
    // (x + r)/D of the shutter).
    for (i, c) in coverage.iter().enumerate().take(p0).skip(first) {
        let expected = (centre(i) + r) / d;
        assert!((c - expected).abs() < 0.002, "pixel {i}: {c}");
    }
    // What the sphere covers is conserved: ∫ coverage dx = 2r.
    let area: f32 = coverage.iter().sum::<f32>() * pixel;
    assert!((area - 2.0 * r).abs() < 0.01, "∫ coverage = {area}");
}

fn mesh_world(accel: SceneAccel, world_from_object: Mat4, tris: &[CoreTri]) -> World {
    let shading = tris
        .iter()
        .zip(&accel.instance_mesh(0).triangles)
        .map(|(t, p)| tri_shading(t, *p))
        .collect();
    World {
        accel,
        instances: vec![InstanceShading {
            mesh: 0,
            world_from_object: Some(world_from_object),
            normal_from_object: Mat3::from_mat4(world_from_object).inverse().transpose(),
        }],
        mesh_shading: vec![Arc::new(shading)],
        materials: vec![diffuse(Rgb::splat(0.5))],
        ..World::default()
    }
}

/// Rays from a ring of origins towards the origin's neighbourhood.
fn probe_rays(time: f32) -> Vec<Ray> {
    (0..400)
        .map(|i| {
            let a = i as f32 * 0.37;
            let o = Vec3::new(4.0 * a.cos(), 1.5 * (0.7 * a).sin(), 4.0 * a.sin());
            let target = Vec3::new(0.3 * (1.3 * a).sin(), 0.2 * a.cos(), 0.3 * (2.1 * a).cos());
            Ray::new(o, (target - o).normalize()).at_time(time)
        })
        .collect()
}

/// At every instant, a moving instance is hit and shaded exactly (bit for bit) as a still
/// instance placed by the interpolated transform — translation, slerped rotation and scale.
#[test]
fn a_moving_instance_at_time_t_is_exactly_the_still_instance_at_its_interpolated_transform() {
    let (vertices, tris) = icosphere(2, 1.0, Vec3::ZERO);
    let positions = vertices
        .chunks_exact(3)
        .map(|v| [v[0], v[1], v[2]].map(|p| Vec3::new(p[0], p[1], p[2])))
        .collect();
    let mesh = Arc::new(MeshAccel::build(positions).unwrap());
    let motion = Motion {
        target: MotionTarget::Instance(0),
        keys: vec![
            key(
                0.0,
                Vec3::new(-0.5, 0.0, 0.0),
                Quat::IDENTITY,
                Vec3::splat(0.6),
            ),
            key(
                0.4,
                Vec3::new(0.2, 0.3, 0.1),
                Quat::from_rotation_y(1.2) * Quat::from_rotation_x(0.4),
                Vec3::new(0.8, 0.5, 0.7),
            ),
            key(
                1.0,
                Vec3::new(0.6, -0.2, 0.0),
                Quat::from_rotation_z(2.5),
                Vec3::splat(0.9),
            ),
        ],
    };
    let rest = Mat4::from_translation(Vec3::new(9.0, 9.0, 9.0));
    let moving = SceneAccel::build_moving(
        &[(Arc::clone(&mesh), rest)],
        vec![],
        std::slice::from_ref(&motion),
        [0.0, 1.0],
        MotionParams::default(),
    )
    .unwrap();
    let moving = mesh_world(moving, rest, &tris);
    let mut hits = 0;
    for time in [0.0, 0.13, 0.4, 0.55, 0.999] {
        let m = motion.at(time).matrix();
        let still = SceneAccel::build(&[(Arc::clone(&mesh), m)], vec![]).unwrap();
        let still = mesh_world(still, m, &tris);
        for ray in probe_rays(time) {
            let (a, b) = (
                moving.accel.closest_hit(&ray),
                still.accel.closest_hit(&ray),
            );
            assert_eq!(a, b, "time {time}");
            assert_eq!(moving.accel.any_hit(&ray), still.accel.any_hit(&ray));
            if let Some(h) = a {
                hits += 1;
                let (sa, sb) = (moving.surface(&ray, &h), still.surface(&ray, &h));
                assert_eq!((sa.p, sa.ng, sa.ns, sa.uv), (sb.p, sb.ng, sb.ns, sb.uv));
            }
        }
    }
    assert!(hits > 500, "the probe rays hit the mesh ({hits} hits)");
}

/// A moving shape at time t is hit and shaded exactly as the still shape moved by the
/// interpolated translation; a moving plane (unbounded) too.
#[test]
fn moving_shapes_are_exactly_the_still_shapes_at_their_interpolated_positions() {
    let shapes = [
        ShapeGeometry::Sphere {
            center: Vec3::new(0.0, 0.2, 0.0),
            radius: 0.7,
        },
        ShapeGeometry::Box {
            min: Vec3::new(0.5, -0.5, -0.5),
            max: Vec3::new(1.2, 0.4, 0.3),
        },
        ShapeGeometry::Plane {
            point: Vec3::new(0.0, -1.0, 0.0),
            normal: Vec3::Y,
        },
    ];
    let motion = vec![
        slide(
            MotionTarget::Shape(0),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.5, 0.0),
        ),
        slide(
            MotionTarget::Shape(1),
            Vec3::ZERO,
            Vec3::new(-2.0, 0.0, 0.7),
        ),
        slide(MotionTarget::Shape(2), Vec3::ZERO, Vec3::new(0.0, 0.8, 0.0)),
    ];
    let world = |accel, shapes: &[ShapeGeometry]| World {
        accel,
        shapes: shapes
            .iter()
            .map(|&geometry| Shape {
                geometry,
                material: 0,
            })
            .collect(),
        ..World::default()
    };
    let moving = SceneAccel::build_moving(
        &[],
        shapes.to_vec(),
        &motion,
        [0.0, 1.0],
        MotionParams::default(),
    )
    .unwrap();
    let moving = world(moving, &shapes);
    let mut hits = [0; 3];
    for time in [0.0, 0.21, 0.5, 0.77, 1.0] {
        let at = |i: usize| motion[i].at(time).translation;
        let placed = vec![
            ShapeGeometry::Sphere {
                center: Vec3::new(0.0, 0.2, 0.0) + at(0),
                radius: 0.7,
            },
            ShapeGeometry::Box {
                min: Vec3::new(0.5, -0.5, -0.5) + at(1),
                max: Vec3::new(1.2, 0.4, 0.3) + at(1),
            },
            ShapeGeometry::Plane {
                point: Vec3::new(0.0, -1.0, 0.0) + at(2),
                normal: Vec3::Y,
            },
        ];
        for (i, p) in placed.iter().enumerate() {
            assert_eq!(moving.accel.shape_at(i, time), *p);
        }
        let still = world(SceneAccel::build(&[], placed.clone()).unwrap(), &placed);
        for ray in probe_rays(time) {
            let (a, b) = (
                moving.accel.closest_hit(&ray),
                still.accel.closest_hit(&ray),
            );
            assert_eq!(a, b, "time {time}");
            assert_eq!(moving.accel.any_hit(&ray), still.accel.any_hit(&ray));
            if let Some(h) = a {
                hits[(h.prim - moving.accel.triangle_count()) as usize] += 1;
                let (sa, sb) = (moving.surface(&ray, &h), still.surface(&ray, &h));
                assert_eq!((sa.p, sa.ng, sa.uv), (sb.p, sb.ng, sb.uv));
            }
        }
    }
    assert!(hits.iter().all(|&n| n > 20), "every shape is hit: {hits:?}");
}

/// A camera sliding by +d sees, at every instant, what a still camera sees of the scene
/// slid by −d: the same pixels hit, at the same distances. Its rays carry their instant.
#[test]
fn a_moving_camera_sees_the_scene_moving_the_other_way() {
    let view = View::look_at(Vec3::new(0.0, 0.0, 6.0), Vec3::ZERO, Vec3::Y, 0.6).unwrap();
    let d = Vec3::new(1.5, -0.4, 0.0);
    let camera_motion = Motion {
        target: MotionTarget::Camera,
        keys: vec![
            key(0.0, view.position(), Quat::IDENTITY, Vec3::ONE),
            key(1.0, view.position() + d, Quat::IDENTITY, Vec3::ONE),
        ],
    };
    let sphere = ShapeGeometry::Sphere {
        center: Vec3::ZERO,
        radius: 1.0,
    };
    let still_scene = SceneAccel::build(&[], vec![sphere]).unwrap();
    let moving_scene = SceneAccel::build_moving(
        &[],
        vec![sphere],
        &[slide(MotionTarget::Shape(0), Vec3::ZERO, -d)],
        [0.0, 1.0],
        MotionParams::default(),
    )
    .unwrap();
    let moving_camera = Camera::new(&view, 48, 32).with_motion(Some(camera_motion));
    let still_camera = Camera::new(&view, 48, 32);
    let mut hits = 0;
    for time in [0.0, 0.3, 0.8, 1.0] {
        for y in 0..32 {
            for x in 0..48 {
                let raster = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let a = moving_camera.lens_ray_at(raster, Vec2::splat(0.5), time);
                let b = still_camera.lens_ray_at(raster, Vec2::splat(0.5), time);
                assert_eq!((a.time, b.time), (time, time));
                let (ha, hb) = (still_scene.closest_hit(&a), moving_scene.closest_hit(&b));
                assert_eq!(ha.is_some(), hb.is_some(), "pixel ({x}, {y}) at {time}");
                if let (Some(ha), Some(hb)) = (ha, hb) {
                    hits += 1;
                    assert!((ha.t - hb.t).abs() < 1e-4, "{} vs {}", ha.t, hb.t);
                }
            }
        }
    }
    assert!(hits > 400, "{hits}");
    // Still, `lens_ray_at` is `lens_ray` with the time set.
    let raster = Vec2::new(10.5, 20.5);
    assert_eq!(
        still_camera.lens_ray_at(raster, Vec2::splat(0.3), 0.7),
        still_camera.lens_ray(raster, Vec2::splat(0.3)).at_time(0.7)
    );
}

fn err(core: &mut CpuCore, motion: Motion) -> String {
    core.set_motion(&[motion]).unwrap_err().to_string()
}

#[test]
fn bad_motion_keys_are_refused_with_what_is_wrong() {
    let mut core = CpuCore::new();
    let good = slide(MotionTarget::Instance(2), Vec3::ZERO, Vec3::X);
    core.set_motion(std::slice::from_ref(&good)).unwrap();
    let with_key = |k: TransformKey| Motion {
        keys: vec![good.keys[0], k],
        ..good.clone()
    };
    let k1 = good.keys[1];
    let cases = [
        (
            with_key(TransformKey {
                translation: Vec3::new(f32::NAN, 0.0, 0.0),
                ..k1
            }),
            "instance 2: motion: key 1 has a NaN or infinite value",
        ),
        (
            with_key(TransformKey { time: 0.0, ..k1 }),
            "key 1 at time 0 does not come after key 0",
        ),
        (
            with_key(TransformKey {
                rotation: Quat::from_xyzw(0.0, 0.0, 0.0, 2.0),
                ..k1
            }),
            "key 1 rotation is not a unit quaternion",
        ),
        (
            with_key(TransformKey {
                scale: Vec3::new(1.0, 0.0, 1.0),
                ..k1
            }),
            "key 1 scale",
        ),
        (
            Motion {
                keys: vec![],
                ..good.clone()
            },
            "needs at least one key",
        ),
        (
            Motion {
                target: MotionTarget::Shape(0),
                keys: vec![key(0.0, Vec3::ZERO, Quat::from_rotation_y(0.5), Vec3::ONE)],
            },
            "shape 0: motion: key 0 rotates or scales, but shapes move by translation only",
        ),
        (
            Motion {
                target: MotionTarget::Camera,
                keys: vec![key(0.0, Vec3::ZERO, Quat::IDENTITY, Vec3::splat(2.0))],
            },
            "view: camera motion: key 0 scales",
        ),
    ];
    for (motion, expected) in cases {
        let e = err(&mut core, motion);
        assert!(e.contains(expected), "{e:?} should say {expected:?}");
    }
    let twice = core
        .set_motion(&[good.clone(), good.clone()])
        .unwrap_err()
        .to_string();
    assert!(twice.contains("more than one motion"), "{twice}");
    // A motion of an instance that does not exist is refused when the world is assembled.
    core.set_motion(&[good]).unwrap();
    core.set_materials(&[diffuse(Rgb::splat(0.5))]).unwrap();
    core.set_view(&View::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 1.0).unwrap())
        .unwrap();
    let mut fb = FrameBuffer::new(4, 4).unwrap();
    let e = core
        .render(&RenderSettings::default(), &mut fb, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("instance 2: motion: it does not exist (0 instances set)"),
        "{e}"
    );
}

/// Through the whole core: a scene whose sphere moves renders at instant 0 (the instant the
/// integrators' camera rays sample when they do not sample the shutter) exactly as the still
/// scene with the sphere where its first key puts it.
#[test]
fn the_core_renders_moving_geometry_where_it_is_at_the_rays_instant() {
    let view = View::look_at(Vec3::new(0.0, 1.0, 5.0), Vec3::ZERO, Vec3::Y, 0.8)
        .unwrap()
        .with_shutter(0.0, 1.0);
    let materials = [diffuse(Rgb::new(0.8, 0.3, 0.2)), diffuse(Rgb::splat(0.5))];
    let lights = [Light::Point {
        position: Vec3::new(2.0, 4.0, 3.0),
        intensity: Rgb::splat(30.0),
    }];
    let floor = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::new(0.0, -1.0, 0.0),
            normal: Vec3::Y,
        },
        material: 1,
    };
    let start = Vec3::new(-0.8, 0.0, 0.0);
    let mut moving = core_with(
        &materials,
        &[sphere(Vec3::ZERO, 0.6, 0), floor],
        &lights,
        Rgb::splat(0.1),
        view,
    );
    moving
        .set_motion(&[slide(
            MotionTarget::Shape(0),
            start,
            start + Vec3::new(3.0, 0.0, 0.0),
        )])
        .unwrap();
    let mut still = core_with(
        &materials,
        &[sphere(start, 0.6, 0), floor],
        &lights,
        Rgb::splat(0.1),
        view,
    );
    let (a, b) = (
        render(&mut moving, 40, 30, 1, 2),
        render(&mut still, 40, 30, 1, 2),
    );
    assert_eq!(a.to_rgb(), b.to_rgb());
    let mut unmoved = core_with(
        &materials,
        &[sphere(Vec3::ZERO, 0.6, 0), floor],
        &lights,
        Rgb::splat(0.1),
        view,
    );
    assert_ne!(render(&mut unmoved, 40, 30, 1, 2).to_rgb(), a.to_rgb());
}
