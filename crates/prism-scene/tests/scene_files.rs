//! The scene files shipped in `scenes/`: every one parses, and the reference scenes are
//! exactly those of `shared/refs/README.md`.

use prism_core::{Albedo, Environment, Light, Material, ShapeGeometry, View};
use prism_math::{Mat4, Rgb, Vec3};
use prism_scene::{Scene, builtin_default, load};
use std::path::{Path, PathBuf};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

fn load_clean(name: &str) -> Scene {
    let (scene, report) = load(&scenes_dir().join(name)).unwrap_or_else(|e| panic!("{e}"));
    assert!(report.warnings.is_empty(), "{name}: {:?}", report.warnings);
    scene
}

#[test]
fn every_scene_file_parses_without_warnings() {
    let mut count = 0;
    for entry in std::fs::read_dir(scenes_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let (_, report) = load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                report.warnings.is_empty(),
                "{}: {:?}",
                path.display(),
                report.warnings
            );
            count += 1;
        }
    }
    assert!(count >= 4, "only {count} scene files found");
}

#[test]
fn builtin_default_is_whitted_classic() {
    assert_eq!(builtin_default(), load_clean("whitted-classic.toml"));
}

/// The camera, floor and light 1 that `whitted_classic` and `diffuse_only` share.
fn check_shared_layout(scene: &Scene) {
    let view = View::look_at(
        Vec3::new(0.0, 1.6, 6.5),
        Vec3::new(0.2, 0.9, -1.0),
        Vec3::Y,
        40f32.to_radians(),
    );
    assert_eq!(Some(scene.camera), view);
    assert!((scene.camera.fov_y - 0.6981317).abs() < 1e-6); // info.json's yfov
    assert_eq!(scene.environment, Environment::Constant(Rgb::BLACK));
    assert_eq!(
        scene.lights[0],
        Light::Point {
            position: Vec3::new(-3.0, 6.0, 4.0),
            intensity: Rgb::splat(100.0)
        }
    );

    // The floor: one two-triangle mesh, identity instance, y = 0 over x ∈ [−8, 8],
    // z ∈ [−16, 6], facing +Y.
    assert_eq!(scene.meshes.len(), 1);
    assert_eq!(scene.instances.len(), 1);
    assert_eq!(scene.instances[0].world_from_object, Mat4::IDENTITY);
    let floor = &scene.meshes[0];
    let (lo, hi) = floor
        .positions
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    assert_eq!(
        (lo, hi),
        (Vec3::new(-8.0, 0.0, -16.0), Vec3::new(8.0, 0.0, 6.0))
    );
    let mut area = 0.0;
    for t in &floor.triangles {
        let [a, b, c] = t.map(|i| floor.positions[i as usize]);
        let n = (b - a).cross(c - a);
        assert!(
            n.y > 0.0 && n.x == 0.0 && n.z == 0.0,
            "triangle {t:?} does not face +Y"
        );
        area += n.length() / 2.0;
    }
    assert_eq!(area, 16.0 * 22.0);

    // Its checkerboard: cell (i, k) counted from x = −8, z = −16 is red when i + k is even.
    let m = floor.materials[0] as usize;
    assert!(floor.materials.iter().all(|&i| i as usize == m));
    let Material::Diffuse { albedo } = scene.materials[m] else {
        panic!("floor is not diffuse")
    };
    let red = Rgb::new(0.75, 0.12, 0.10);
    let yellow = Rgb::new(0.80, 0.72, 0.15);
    assert_eq!(
        albedo,
        Albedo::Checker {
            even: red,
            odd: yellow,
            cell_size: 1.0,
            origin: Vec3::new(-8.0, 0.0, -16.0),
            u_axis: Vec3::X,
            v_axis: Vec3::Z,
        }
    );
    assert_eq!(albedo.at(Vec3::new(-7.5, 0.0, -15.5)), red); // cell (0, 0)
    assert_eq!(albedo.at(Vec3::new(-6.5, 0.0, -15.5)), yellow); // cell (1, 0)
    assert_eq!(albedo.at(Vec3::new(0.5, 0.0, 0.5)), red); // cell (8, 16)
}

/// The sphere of `scene.shapes[i]` and its material.
fn sphere(scene: &Scene, i: usize) -> (Vec3, f32, Material) {
    let s = scene.shapes[i];
    let ShapeGeometry::Sphere { center, radius } = s.geometry else {
        panic!("not a sphere")
    };
    (center, radius, scene.materials[s.material as usize])
}

#[test]
fn whitted_classic_is_the_reference_scene() {
    let scene = load_clean("whitted-classic.toml");
    check_shared_layout(&scene);
    assert_eq!(scene.lights.len(), 2);
    assert_eq!(
        scene.lights[1],
        Light::Point {
            position: Vec3::new(4.0, 5.0, -3.0),
            intensity: Rgb::splat(60.0)
        }
    );
    assert_eq!(scene.shapes.len(), 3);
    assert_eq!(
        sphere(&scene, 0),
        (
            Vec3::new(-1.5, 1.0, -1.5),
            1.0,
            Material::Mirror {
                roughness: 0.0,
                tint: Rgb::WHITE
            }
        )
    );
    assert_eq!(
        sphere(&scene, 1),
        (
            Vec3::new(0.6, 0.8, 1.2),
            0.8,
            Material::Dielectric {
                roughness: 0.0,
                ior: 1.5,
                absorption: Rgb::BLACK
            }
        )
    );
    let (center, radius, material) = sphere(&scene, 2);
    assert_eq!((center, radius), (Vec3::new(2.4, 0.7, -0.6), 0.7));
    let Material::Dielectric {
        ior, absorption, ..
    } = material
    else {
        panic!()
    };
    assert_eq!(ior, 1.5);
    // σa = −ln(c) / 0.8 for c = (0.25, 0.65, 0.95).
    let expected = [0.25f32, 0.65, 0.95].map(|c| -c.ln() / 0.8);
    for (got, want) in absorption.to_array().iter().zip(expected) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
}

#[test]
fn diffuse_only_is_the_reference_scene() {
    let scene = load_clean("diffuse-only.toml");
    check_shared_layout(&scene);
    assert_eq!(scene.lights.len(), 1);
    let lambert = |r, g, b| Material::Diffuse {
        albedo: Albedo::Constant(Rgb::new(r, g, b)),
    };
    assert_eq!(
        sphere(&scene, 0),
        (Vec3::new(-1.5, 1.0, -1.5), 1.0, lambert(0.8, 0.8, 0.8))
    );
    assert_eq!(
        sphere(&scene, 1),
        (Vec3::new(0.6, 0.8, 1.2), 0.8, lambert(0.2, 0.7, 0.2))
    );
    assert_eq!(
        sphere(&scene, 2),
        (Vec3::new(2.4, 0.7, -0.6), 0.7, lambert(0.2, 0.3, 0.8))
    );
}

#[test]
fn cornell_box_is_closed_and_lit_from_inside() {
    let scene = load_clean("cornell-box.toml");
    let boxes: Vec<(Vec3, Vec3)> = scene
        .shapes
        .iter()
        .filter_map(|s| match s.geometry {
            ShapeGeometry::Box { min, max } => Some((min, max)),
            _ => None,
        })
        .collect();
    assert_eq!(boxes.len(), 6);
    // A grid of points just outside the room's inside (x ∈ [−1, 1], y ∈ [0, 2],
    // z ∈ [−1, 2]), on all six sides: every one lies in some wall, so the room is closed.
    let inside = |p: Vec3| {
        boxes
            .iter()
            .any(|(lo, hi)| p.cmpge(*lo).all() && p.cmple(*hi).all())
    };
    let (lo, hi) = (Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 2.0));
    let steps = 20;
    for axis in 0..3 {
        for side in [lo[axis] - 0.05, hi[axis] + 0.05] {
            for i in 0..=steps {
                for j in 0..=steps {
                    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
                    let mut p = Vec3::ZERO;
                    p[axis] = side;
                    p[a] = lo[a] + (hi[a] - lo[a]) * i as f32 / steps as f32;
                    p[b] = lo[b] + (hi[b] - lo[b]) * j as f32 / steps as f32;
                    assert!(inside(p), "gap in the walls at {p}");
                }
            }
        }
    }
    let Light::Point { position, .. } = scene.lights[0] else {
        panic!("not a point light")
    };
    assert!(position.cmpgt(lo).all() && position.cmplt(hi).all() && position.y > 1.9);
    assert!(scene.camera.position().cmpgt(lo).all() && scene.camera.position().cmplt(hi).all());
    let kinds: Vec<_> = scene
        .shapes
        .iter()
        .map(|s| scene.materials[s.material as usize])
        .collect();
    assert!(kinds.iter().any(|m| matches!(m, Material::Mirror { .. })));
    assert!(
        kinds
            .iter()
            .any(|m| matches!(m, Material::Dielectric { .. }))
    );
    let names = &scene.material_names;
    for wall in ["white", "red", "green"] {
        assert!(names.iter().any(|n| n == wall));
    }
}

#[test]
fn showcase_has_one_of_everything() {
    let scene = load_clean("showcase.toml");
    let shape_kinds: Vec<_> = scene
        .shapes
        .iter()
        .map(|s| match s.geometry {
            ShapeGeometry::Sphere { .. } => "sphere",
            ShapeGeometry::Plane { .. } => "plane",
            ShapeGeometry::Disk { .. } => "disk",
            ShapeGeometry::Box { .. } => "box",
        })
        .collect();
    for kind in ["sphere", "plane", "disk", "box"] {
        assert!(shape_kinds.contains(&kind), "no {kind}");
    }
    let octahedron = scene
        .meshes
        .iter()
        .position(|m| m.name == "octahedron")
        .unwrap();
    let names: Vec<_> = scene.meshes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["octahedron", "triangles"]);
    let m = &scene.meshes[octahedron];
    assert!(m.normals.is_some() && m.uvs.is_some());
    assert_ne!(
        scene.instances[octahedron].world_from_object,
        Mat4::IDENTITY
    );
    // Every face is counter-clockwise seen from outside: its normal points away from the centre.
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        assert!(
            (b - a).cross(c - a).dot(a + b + c) > 0.0,
            "face {t:?} faces inwards"
        );
    }
    let mut material_kinds = [false; 5];
    for mat in &scene.materials {
        match mat {
            Material::Diffuse {
                albedo: Albedo::Constant(_),
            } => material_kinds[0] = true,
            Material::Mirror { .. } => material_kinds[1] = true,
            Material::PartialSpecular {
                albedo: Albedo::Checker { .. },
                ..
            } => material_kinds[2] = true,
            Material::Dielectric { absorption, .. } if !absorption.is_black() => {
                material_kinds[3] = true
            }
            _ => material_kinds[4] = true,
        }
    }
    assert_eq!(material_kinds, [true, true, true, true, false]);
    let light_kinds: Vec<_> = scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Point { .. } => 0,
            Light::Directional { .. } => 1,
            Light::Spot { .. } => 2,
            _ => 3,
        })
        .collect();
    assert_eq!(light_kinds, [0, 1, 2]);
}

#[test]
fn the_example_in_the_format_reference_parses() {
    let doc = std::fs::read_to_string(scenes_dir().join("../docs/scene-format.md")).unwrap();
    let section = doc
        .split("## A complete example")
        .nth(1)
        .expect("no example section");
    let example = section
        .split("```toml\n")
        .nth(1)
        .and_then(|s| s.split("```").next())
        .expect("no toml block in the example section");
    let (scene, report) = prism_scene::parse_toml(example, Path::new("docs/scene-format.md"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_eq!(
        (scene.shapes.len(), scene.meshes.len(), scene.lights.len()),
        (2, 1, 2)
    );
}
