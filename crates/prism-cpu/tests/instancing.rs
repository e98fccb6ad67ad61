//! The two-level acceleration structure: a mesh stored once and placed many times renders as
//! the same geometry baked into world space, and instances move without rebuilding meshes.

mod common;

use common::*;
use prism_core::*;
use prism_cpu::CpuCore;
use prism_math::{Mat3, Quat};

fn transforms() -> Vec<Mat4> {
    (0..12)
        .map(|i| {
            let a = i as f32 * std::f32::consts::FRAC_PI_6;
            Mat4::from_scale_rotation_translation(
                Vec3::splat(0.2 + 0.03 * i as f32),
                Quat::from_rotation_y(a) * Quat::from_rotation_x(0.3 * a),
                Vec3::new(1.6 * a.cos(), 0.4 + 0.1 * i as f32, 1.6 * a.sin() - 1.0),
            )
        })
        .collect()
}

fn setup(core: &mut CpuCore) {
    core.set_materials(&[diffuse(Rgb::new(0.7, 0.6, 0.5)), diffuse(Rgb::splat(0.5))])
        .unwrap();
    core.set_shapes(&[Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 1,
    }])
    .unwrap();
    core.set_lights(&[Light::Point {
        position: Vec3::new(1.0, 5.0, 3.0),
        intensity: Rgb::splat(40.0),
    }])
    .unwrap();
    core.set_view(
        &View::look_at(
            Vec3::new(0.0, 2.5, 4.0),
            Vec3::new(0.0, 0.6, -1.0),
            Vec3::Y,
            0.9,
        )
        .unwrap(),
    )
    .unwrap();
}

/// Fraction of pixels whose channels differ by more than `tol`.
fn differing(a: &FrameBuffer, b: &FrameBuffer, tol: f32) -> f64 {
    let (a, b) = (a.to_rgb(), b.to_rgb());
    let n = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| {
            (x.r - y.r).abs() > tol || (x.g - y.g).abs() > tol || (x.b - y.b).abs() > tol
        })
        .count();
    n as f64 / a.len() as f64
}

#[test]
fn instances_render_like_the_same_geometry_baked_into_world_space() {
    let (verts, tris) = icosphere(2, 1.0, Vec3::ZERO);
    let xfs = transforms();

    // One mesh, twelve instances.
    let mut instanced = CpuCore::new();
    setup(&mut instanced);
    instanced.set_mesh(0, &verts, &tris).unwrap();
    let instances: Vec<Instance> = xfs
        .iter()
        .map(|&m| Instance {
            mesh: 0,
            world_from_object: m,
        })
        .collect();
    instanced.set_instances(&instances).unwrap();
    let a = render(&mut instanced, 120, 80, 1, 0);

    // Twelve meshes baked into world space, identity instances.
    let mut baked = CpuCore::new();
    setup(&mut baked);
    let normal_m = |m: &Mat4| Mat3::from_mat4(*m).inverse().transpose();
    for (i, m) in xfs.iter().enumerate() {
        let v: Vec<[f32; 4]> = verts
            .iter()
            .map(|v| {
                m.transform_point3(Vec3::new(v[0], v[1], v[2]))
                    .extend(1.0)
                    .to_array()
            })
            .collect();
        let t: Vec<CoreTri> = tris
            .iter()
            .map(|t| CoreTri {
                tangents: [[0.0; 4]; 3],
                normals: t
                    .normals
                    .map(|n| (normal_m(m) * Vec3::from(n)).normalize().to_array()),
                ..*t
            })
            .collect();
        baked.set_mesh(i as u32, &v, &t).unwrap();
    }
    let identity: Vec<Instance> = (0..12)
        .map(|i| Instance {
            mesh: i,
            world_from_object: Mat4::IDENTITY,
        })
        .collect();
    baked.set_instances(&identity).unwrap();
    let b = render(&mut baked, 120, 80, 1, 0);

    assert!(
        a.to_rgb().iter().filter(|c| c.r > 0.0).count() > 1000,
        "the scene is lit"
    );
    // Float noise only: the transforms round differently, which can move a silhouette pixel.
    let off = differing(&a, &b, 1e-3);
    assert!(off < 0.01, "{:.2} % of pixels differ", 100.0 * off);
}

#[test]
fn moving_an_instance_keeps_its_mesh_and_moves_its_image() {
    let (verts, tris) = icosphere(2, 0.5, Vec3::ZERO);
    let mut core = CpuCore::new();
    setup(&mut core);
    core.set_mesh(0, &verts, &tris).unwrap();
    let at = |x: f32| Instance {
        mesh: 0,
        world_from_object: Mat4::from_translation(Vec3::new(x, 0.5, -1.0)),
    };
    core.set_instances(&[at(-1.0)]).unwrap();
    let left = render(&mut core, 96, 64, 1, 0);
    core.set_instances(&[at(1.0)]).unwrap();
    let right = render(&mut core, 96, 64, 1, 0);
    let moved = differing(&left, &right, 1e-3);
    assert!(moved > 0.01, "the sphere moved: {moved}");
    // Moving it back gives the first image exactly.
    core.set_instances(&[at(-1.0)]).unwrap();
    assert_eq!(render(&mut core, 96, 64, 1, 0), left);
    // Replacing the mesh (same index) takes effect too.
    let (small, small_tris) = icosphere(1, 0.25, Vec3::ZERO);
    core.set_mesh(0, &small, &small_tris).unwrap();
    assert!(differing(&render(&mut core, 96, 64, 1, 0), &left, 1e-3) > 0.01);
}

/// A floor modelled far from its own origin and translated back to world y = 0 (as the
/// glTF Cornell box of `shared/scenes/CornellBox-bevy`, built around (−278, 274, −280)):
/// its hit points carry the rounding error of the object coordinates (~ulp(300) ≈ 3e-5),
/// which the relative offset near world 0 (1.5e-5) does not cover. Shadow rays must still
/// leave the floor: every floor pixel is lit.
#[test]
fn a_translated_floor_near_world_zero_does_not_shadow_itself() {
    const LIFT: f32 = 300.0;
    let quad = [
        [-LIFT, LIFT, -LIFT],
        [-LIFT, LIFT, LIFT],
        [LIFT, LIFT, LIFT],
        [LIFT, LIFT, -LIFT],
    ];
    let verts: Vec<[f32; 4]> = [0, 1, 2, 0, 2, 3]
        .iter()
        .map(|&i: &usize| {
            let [x, y, z] = quad[i];
            [x, y, z, 0.0]
        })
        .collect();
    let tri = CoreTri {
        normals: [[0.0, 1.0, 0.0]; 3],
        uvs: [[0.0; 2]; 3],
        material: 0,
        tangents: [[0.0; 4]; 3],
    };
    let mut core = core_with(
        &[diffuse(Rgb::splat(0.8))],
        &[],
        &[Light::Point {
            position: Vec3::new(40.0, 60.0, -30.0),
            intensity: Rgb::splat(4000.0),
        }],
        Rgb::BLACK,
        View::look_at(
            Vec3::new(0.0, 30.0, 60.0),
            Vec3::new(0.0, 0.0, 20.0),
            Vec3::Y,
            0.9,
        )
        .unwrap(),
    );
    core.set_mesh(0, &verts, &[tri, tri]).unwrap();
    core.set_instances(&[Instance {
        mesh: 0,
        world_from_object: Mat4::from_translation(Vec3::new(0.0, -LIFT, 0.0)),
    }])
    .unwrap();
    let image = render(&mut core, 160, 100, 1, 0).to_rgb();
    // The camera sees only floor (it looks down, the floor reaches past the image edges).
    let dark = image.iter().filter(|c| c.r <= 0.0).count();
    assert_eq!(
        dark,
        0,
        "{dark} of {} floor pixels shadow themselves",
        image.len()
    );
}
