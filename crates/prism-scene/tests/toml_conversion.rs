//! What the native TOML loader makes of valid files: units, defaults, conversions, warnings.

use prism_core::{Albedo, Environment, Light, Material, ShapeGeometry, View};
use prism_math::{Mat4, Rgb, Vec2, Vec3};
use prism_scene::{LoadReport, Scene, parse_toml};
use std::path::Path;

const CAMERA: &str = "\
[camera]
position = [0, 1, 5]
look_at = [0, 1, 0]
fov_y = 40
";

fn parse(text: &str) -> (Scene, LoadReport) {
    parse_toml(text, Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

fn close_rgb(a: Rgb, b: Rgb) -> bool {
    (a.r - b.r).abs() < 1e-6 && (a.g - b.g).abs() < 1e-6 && (a.b - b.b).abs() < 1e-6
}

#[test]
fn minimal_scene_takes_the_defaults() {
    let (scene, report) = parse(CAMERA);
    assert_eq!(scene.environment, Environment::Constant(Rgb::BLACK));
    let view = View::look_at(
        Vec3::new(0.0, 1.0, 5.0),
        Vec3::Y,
        Vec3::Y,
        40f32.to_radians(),
    );
    assert_eq!(Some(scene.camera), view);
    assert!(scene.materials.is_empty() && scene.shapes.is_empty() && scene.meshes.is_empty());
    assert!(scene.instances.is_empty() && scene.lights.is_empty());
    // No shapes and no lights: both are worth a warning.
    assert_eq!(report.warnings.len(), 2, "{:?}", report.warnings);
    assert!(report.warnings.iter().any(|w| w.contains("no lights")));
    assert!(report.warnings.iter().any(|w| w.contains("no shapes")));
}

#[test]
fn camera_up_is_used() {
    let text = CAMERA.replace("fov_y = 40", "fov_y = 30\nup = [1, 0, 0]");
    let (scene, _) = parse(&text);
    let view = View::look_at(
        Vec3::new(0.0, 1.0, 5.0),
        Vec3::Y,
        Vec3::X,
        30f32.to_radians(),
    );
    assert_eq!(Some(scene.camera), view);
}

#[test]
fn background_is_a_radiance() {
    let (scene, _) = parse(&format!("background = [0.5, 2, 0]\n{CAMERA}"));
    assert_eq!(
        scene.environment,
        Environment::Constant(Rgb::new(0.5, 2.0, 0.0))
    );
}

#[test]
fn materials_keep_file_order_and_names() {
    let text = format!(
        "{CAMERA}[materials.zeta]\ntype = \"mirror\"\n[materials.alpha]\ntype = \"mirror\"\ntint = [0.5, 0.5, 0.5]\n"
    );
    let (scene, report) = parse(&text);
    assert_eq!(scene.material_names, ["zeta", "alpha"]);
    assert_eq!(
        scene.materials[0],
        Material::Mirror {
            roughness: 0.0,
            tint: Rgb::WHITE
        }
    );
    assert_eq!(
        scene.materials[1],
        Material::Mirror {
            roughness: 0.0,
            tint: Rgb::splat(0.5)
        }
    );
    // Neither is used.
    let unused: Vec<_> = report
        .warnings
        .iter()
        .filter(|w| w.contains("no shape uses it"))
        .collect();
    assert_eq!(unused.len(), 2);
    assert!(
        unused[0].starts_with("t.toml:5:12: material `zeta`"),
        "{}",
        unused[0]
    );
}

#[test]
fn diffuse_colour_and_checker() {
    let text = format!(
        "{CAMERA}[materials.plain]\ntype = \"diffuse\"\ncolor = [0.1, 0.2, 0.3]\n\
         [materials.board]\ntype = \"diffuse\"\nchecker = {{ even = [1, 0, 0], odd = [0, 1, 0] }}\n\
         [materials.tilted]\ntype = \"diffuse\"\nchecker = {{ even = [1, 1, 1], odd = [0, 0, 0], cell_size = 0.5, origin = [1, 2, 3], u_axis = [0, 2, 0], v_axis = [0, 0, -3] }}\n"
    );
    let (scene, _) = parse(&text);
    assert_eq!(
        scene.materials[0],
        Material::Diffuse {
            albedo: Albedo::Constant(Rgb::new(0.1, 0.2, 0.3))
        }
    );
    assert_eq!(
        scene.materials[1],
        Material::Diffuse {
            albedo: Albedo::Checker {
                even: Rgb::new(1.0, 0.0, 0.0),
                odd: Rgb::new(0.0, 1.0, 0.0),
                cell_size: 1.0,
                origin: Vec3::ZERO,
                u_axis: Vec3::X,
                v_axis: Vec3::Z,
            }
        }
    );
    // Axes are normalised.
    assert_eq!(
        scene.materials[2],
        Material::Diffuse {
            albedo: Albedo::Checker {
                even: Rgb::WHITE,
                odd: Rgb::BLACK,
                cell_size: 0.5,
                origin: Vec3::new(1.0, 2.0, 3.0),
                u_axis: Vec3::Y,
                v_axis: Vec3::NEG_Z,
            }
        }
    );
}

#[test]
fn partial_specular() {
    let text = format!(
        "{CAMERA}[materials.a]\ntype = \"partial_specular\"\ncolor = [0.5, 0.5, 0.5]\nspecularity = 0.3\n"
    );
    let (scene, _) = parse(&text);
    assert_eq!(
        scene.materials[0],
        Material::PartialSpecular {
            roughness: 0.0,
            albedo: Albedo::Constant(Rgb::splat(0.5)),
            specularity: 0.3,
            metallic_roughness: None,
        }
    );
}

#[test]
fn thin_dielectrics_take_a_tint() {
    let text = format!(
        "{CAMERA}[materials.pane]\ntype = \"dielectric\"\nior = 1.5\nthin = true\ntint = [0.2, 0.8, 0.4]\nroughness = 0.3\n\
         [materials.bubble]\ntype = \"dielectric\"\nior = 1.33\nthin = true\n\
         [materials.solid]\ntype = \"dielectric\"\nior = 1.5\nthin = false\n"
    );
    let (scene, _) = parse(&text);
    assert_eq!(
        scene.materials[0],
        Material::ThinDielectric {
            ior: 1.5,
            tint: Rgb::new(0.2, 0.8, 0.4),
            roughness: 0.3
        }
    );
    assert_eq!(
        scene.materials[1],
        Material::ThinDielectric {
            ior: 1.33,
            tint: Rgb::WHITE,
            roughness: 0.0
        }
    );
    assert_eq!(
        scene.materials[2],
        Material::Dielectric {
            ior: 1.5,
            absorption: Rgb::BLACK,
            roughness: 0.0
        }
    );
}

#[test]
fn dielectric_absorption_three_ways() {
    let text = format!(
        "{CAMERA}[materials.clear]\ntype = \"dielectric\"\nior = 1.33\n\
         [materials.direct]\ntype = \"dielectric\"\nior = 1.5\nabsorption = [0.1, 0, 2]\n\
         [materials.khr]\ntype = \"dielectric\"\nior = 1\nattenuation_color = [0.25, 1, 0.5]\nattenuation_distance = 0.8\n"
    );
    let (scene, _) = parse(&text);
    assert_eq!(
        scene.materials[0],
        Material::Dielectric {
            roughness: 0.0,
            ior: 1.33,
            absorption: Rgb::BLACK
        }
    );
    assert_eq!(
        scene.materials[1],
        Material::Dielectric {
            roughness: 0.0,
            ior: 1.5,
            absorption: Rgb::new(0.1, 0.0, 2.0)
        }
    );
    // KHR_materials_volume: σa = −ln(c) / d; a channel of 1 absorbs nothing, exactly.
    let Material::Dielectric {
        ior, absorption, ..
    } = scene.materials[2]
    else {
        panic!()
    };
    assert_eq!(ior, 1.0);
    assert!(close_rgb(
        absorption,
        Rgb::new(-0.25f32.ln() / 0.8, 0.0, -0.5f32.ln() / 0.8)
    ));
    assert_eq!(absorption.g.to_bits(), 0.0f32.to_bits());
    // Beer's law over the attenuation distance gives back the attenuation colour.
    assert!(((-absorption.r * 0.8).exp() - 0.25).abs() < 1e-6);
}

#[test]
fn lights_in_physical_units() {
    let text = format!(
        "{CAMERA}[[lights]]\ntype = \"point\"\nposition = [1, 2, 3]\nintensity = 100\n\
         [[lights]]\ntype = \"point\"\nposition = [0, 0, 0]\ncolor = [1, 0.5, 0]\nintensity = 10\n\
         [[lights]]\ntype = \"directional\"\ndirection = [0, -2, 0]\ncolor = [1, 1, 0.5]\nintensity = 3\n\
         [[lights]]\ntype = \"spot\"\nposition = [0, 5, 0]\ndirection = [0, -1, 0]\nintensity = 7\n\
         [[lights]]\ntype = \"spot\"\nposition = [0, 5, 0]\ndirection = [3, 0, 4]\nintensity = 1\ninner_cone = 10\nouter_cone = 90\n"
    );
    let (scene, report) = parse(&text);
    assert_eq!(
        scene.lights[0],
        Light::Point {
            position: Vec3::new(1.0, 2.0, 3.0),
            intensity: Rgb::splat(100.0)
        }
    );
    assert_eq!(
        scene.lights[1],
        Light::Point {
            position: Vec3::ZERO,
            intensity: Rgb::new(10.0, 5.0, 0.0)
        }
    );
    assert_eq!(
        scene.lights[2],
        Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Rgb::new(3.0, 3.0, 1.5)
        }
    );
    // glTF's defaults: inner 0, outer 45°.
    assert_eq!(
        scene.lights[3],
        Light::Spot {
            position: Vec3::new(0.0, 5.0, 0.0),
            direction: Vec3::NEG_Y,
            intensity: Rgb::splat(7.0),
            inner_cone: 0.0,
            outer_cone: std::f32::consts::FRAC_PI_4,
        }
    );
    let Light::Spot {
        direction,
        inner_cone,
        outer_cone,
        ..
    } = scene.lights[4]
    else {
        panic!()
    };
    assert!(close(direction, Vec3::new(0.6, 0.0, 0.8)));
    assert!((inner_cone - 10f32.to_radians()).abs() < 1e-7);
    assert!((outer_cone - std::f32::consts::FRAC_PI_2).abs() < 1e-7);
    assert!(
        report.warnings.iter().all(|w| !w.contains("light")),
        "{:?}",
        report.warnings
    );
}

#[test]
fn dark_light_is_a_warning() {
    let text =
        format!("{CAMERA}[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = 0\n");
    let (scene, report) = parse(&text);
    assert_eq!(scene.lights.len(), 1);
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.starts_with("t.toml:8:13: light 1 (point): gives no light")),
        "{:?}",
        report.warnings
    );
}

const MATERIALS: &str = "\
[materials.white]
type = \"diffuse\"
color = [0.8, 0.8, 0.8]

[materials.black]
type = \"diffuse\"
color = [0, 0, 0]

[[lights]]
type = \"point\"
position = [0, 5, 0]
intensity = 10
";

#[test]
fn analytic_shapes() {
    let text = format!(
        "{CAMERA}{MATERIALS}\
         [[shapes]]\ntype = \"sphere\"\ncenter = [1, 2, 3]\nradius = 0.5\nmaterial = \"black\"\n\
         [[shapes]]\ntype = \"plane\"\npoint = [0, -1, 0]\nnormal = [0, 0, 5]\nmaterial = \"white\"\n\
         [[shapes]]\ntype = \"disk\"\ncenter = [0, 3, 0]\nnormal = [0, -1, 0]\nradius = 2\nmaterial = \"white\"\n\
         [[shapes]]\ntype = \"box\"\nmin = [-1, -2, -3]\nmax = [1, 2, 3]\nmaterial = \"black\"\n"
    );
    let (scene, report) = parse(&text);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    let g: Vec<_> = scene
        .shapes
        .iter()
        .map(|s| (s.geometry, s.material))
        .collect();
    assert_eq!(
        g,
        [
            (
                ShapeGeometry::Sphere {
                    center: Vec3::new(1.0, 2.0, 3.0),
                    radius: 0.5
                },
                1
            ),
            (
                ShapeGeometry::Plane {
                    point: Vec3::NEG_Y,
                    normal: Vec3::Z
                },
                0
            ),
            (
                ShapeGeometry::Disk {
                    center: Vec3::new(0.0, 3.0, 0.0),
                    normal: Vec3::NEG_Y,
                    radius: 2.0
                },
                0
            ),
            (
                ShapeGeometry::Box {
                    min: Vec3::new(-1.0, -2.0, -3.0),
                    max: Vec3::new(1.0, 2.0, 3.0)
                },
                1
            ),
        ]
    );
    assert!(scene.meshes.is_empty() && scene.instances.is_empty());
}

#[test]
fn tiny_normals_are_normalised() {
    let text = format!(
        "{CAMERA}{MATERIALS}[[shapes]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1e-30, 0]\nmaterial = \"white\"\n\
         [[shapes]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [1e30, 1e30, 0]\nmaterial = \"black\"\n"
    );
    let (scene, _) = parse(&text);
    assert_eq!(
        scene.shapes[0].geometry,
        ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y
        }
    );
    let ShapeGeometry::Plane { normal, .. } = scene.shapes[1].geometry else {
        panic!()
    };
    assert!(close(normal, Vec3::new(1.0, 1.0, 0.0).normalize()));
}

#[test]
fn loose_triangles_share_one_mesh() {
    let text = format!(
        "{CAMERA}{MATERIALS}\
         [[shapes]]\ntype = \"triangle\"\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nmaterial = \"white\"\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"white\"\n\
         [[shapes]]\ntype = \"triangle\"\nvertices = [[0, 0, 1], [1, 0, 1], [0, 1, 1]]\nmaterial = \"black\"\n"
    );
    let (scene, _) = parse(&text);
    assert_eq!(scene.shapes.len(), 1);
    assert_eq!(scene.meshes.len(), 1);
    let m = &scene.meshes[0];
    assert_eq!(m.name, "triangles");
    assert_eq!(m.positions.len(), 6);
    assert_eq!(m.positions[3], Vec3::Z);
    assert_eq!(m.triangles, [[0, 1, 2], [3, 4, 5]]);
    assert_eq!(m.materials, [0, 1]);
    assert_eq!((m.normals.as_ref(), m.uvs.as_ref()), (None, None));
    assert_eq!(scene.instances.len(), 1);
    assert_eq!(scene.instances[0].mesh, 0);
    assert_eq!(scene.instances[0].world_from_object, Mat4::IDENTITY);
}

#[test]
fn mesh_with_everything() {
    let text = format!(
        "{CAMERA}{MATERIALS}\
         [[shapes]]\ntype = \"triangle\"\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nmaterial = \"white\"\n\
         [[shapes]]\ntype = \"mesh\"\nname = \"quad\"\n\
         positions = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]\n\
         normals = [[0, 0, 2], [0, 0, 1], [0, 1, 1], [0, 0, 1]]\n\
         uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]\n\
         triangles = [[0, 1, 2], [0, 2, 3]]\nmaterial = \"black\"\n\
         [[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\n"
    );
    let (scene, report) = parse(&text);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    // Meshes in file order, the loose triangles last.
    let names: Vec<_> = scene.meshes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["quad", "shape 3", "triangles"]);
    let q = &scene.meshes[0];
    assert_eq!(q.triangles, [[0, 1, 2], [0, 2, 3]]);
    assert_eq!(q.materials, [1, 1]);
    let n = q.normals.as_ref().unwrap();
    assert_eq!(n[0], Vec3::Z);
    assert!(close(n[2], Vec3::new(0.0, 1.0, 1.0).normalize()));
    assert_eq!(q.uvs.as_ref().unwrap()[2], Vec2::new(1.0, 1.0));
    let meshes: Vec<u32> = scene.instances.iter().map(|i| i.mesh).collect();
    assert_eq!(meshes, [0, 1, 2]);
    assert!(
        scene
            .instances
            .iter()
            .all(|i| i.world_from_object == Mat4::IDENTITY)
    );
}

#[test]
fn mesh_transform_is_translate_rotate_scale() {
    let mesh = "[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nmaterial = \"white\"\n";
    let text = format!(
        "{CAMERA}{MATERIALS}\
         {mesh}transform = {{ translate = [10, 0, 0], rotate_degrees = [90, 0, 90], scale = [2, 3, 4] }}\n\
         {mesh}transform = {{ scale = 2 }}\n\
         {mesh}transform = {{ rotate_degrees = [0, 90, 0] }}\n"
    );
    let (scene, _) = parse(&text);
    let m = scene.instances[0].world_from_object;
    // T · Rz(90°) · Ry(0) · Rx(90°) · S: x → scaled to 2x → Rx keeps x → Rz turns x into y.
    assert!(close(
        m.transform_point3(Vec3::X),
        Vec3::new(10.0, 2.0, 0.0)
    ));
    // y → 3y → Rx turns y into z → Rz keeps z.
    assert!(close(
        m.transform_point3(Vec3::Y),
        Vec3::new(10.0, 0.0, 3.0)
    ));
    // z → 4z → Rx turns z into −y → Rz turns −y into +x.
    assert!(close(
        m.transform_point3(Vec3::Z),
        Vec3::new(14.0, 0.0, 0.0)
    ));
    assert_eq!(
        scene.instances[1].world_from_object,
        Mat4::from_scale(Vec3::splat(2.0))
    );
    // Right-handed: +90° about y turns +z into +x.
    let r = scene.instances[2].world_from_object;
    assert!(close(r.transform_point3(Vec3::Z), Vec3::X));
    // The positions themselves stay in object space.
    assert_eq!(scene.meshes[0].positions[1], Vec3::X);
}

#[test]
fn degenerate_mesh_triangles_are_a_warning() {
    let text = format!(
        "{CAMERA}{MATERIALS}[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]]\n\
         triangles = [[0, 1, 2], [0, 1, 3], [1, 1, 2]]\nmaterial = \"white\"\n"
    );
    let (scene, report) = parse(&text);
    assert_eq!(scene.meshes[0].triangles.len(), 3);
    assert!(
        report.warnings.iter().any(
            |w| w.starts_with("t.toml:20:25: shape 1 (mesh): 2 degenerate")
                && w.contains("first is triangle 1")
        ),
        "{:?}",
        report.warnings
    );
}

#[test]
fn integers_and_floats_are_both_numbers() {
    let text = format!(
        "{CAMERA}{MATERIALS}[[shapes]]\ntype = \"sphere\"\ncenter = [1, 2.5, -3e0]\nradius = 1\nmaterial = \"white\"\n"
    );
    let (scene, _) = parse(&text);
    assert_eq!(
        scene.shapes[0].geometry,
        ShapeGeometry::Sphere {
            center: Vec3::new(1.0, 2.5, -3.0),
            radius: 1.0
        }
    );
}

#[test]
fn comments_crlf_and_inline_tables_are_plain_toml() {
    let text = "# a comment\r\n[camera] # another\r\nposition = [0, 1, 5]\r\nlook_at = [0, 1, 0]\r\nfov_y = 40\r\n\
                [materials]\r\nm = { type = \"mirror\" }\r\n\
                [[shapes]]\r\ntype = \"sphere\"\r\ncenter = [0, 0, 0]\r\nradius = 1\r\nmaterial = \"m\"\r\n\
                [[lights]]\r\ntype = \"point\"\r\nposition = [0, 5, 0]\r\nintensity = 1\r\n";
    let (scene, report) = parse(text);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_eq!(
        scene.materials,
        [Material::Mirror {
            roughness: 0.0,
            tint: Rgb::WHITE
        }]
    );
}
