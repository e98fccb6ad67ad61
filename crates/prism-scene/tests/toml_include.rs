//! `[[include]]` in the native format: other scene files placed into a TOML scene.

use prism_core::{Light, Material};
use prism_math::{Mat4, Vec3};
use prism_scene::{SceneError, load};
use std::path::Path;

const CUBE_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

const HEAD: &str = r#"
[camera]
position = [0, 2, 6]
look_at = [0, 0, 0]
fov_y = 40

[materials.red]
type = "diffuse"
color = [0.8, 0.1, 0.1]

[[lights]]
type = "point"
position = [0, 5, 5]
intensity = 50
"#;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn an_obj_is_placed_with_a_transform_and_a_material_override() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "cube.obj", CUBE_OBJ);
    let scene = format!(
        "{HEAD}\n[[include]]\nfile = \"cube.obj\"\nmaterial = \"red\"\ntransform = {{ translate = [2, 0, -1], scale = 0.5 }}\n"
    );
    let (s, report) = load(&write(dir.path(), "s.toml", &scene)).unwrap();
    assert_eq!(s.meshes.len(), 1);
    assert_eq!(s.meshes[0].triangles.len(), 12, "six quads");
    assert!(
        s.meshes[0].materials.iter().all(|&m| m == 0),
        "all triangles use `red`"
    );
    assert_eq!(s.materials.len(), 1, "the OBJ's own materials are replaced");
    let expected =
        Mat4::from_translation(Vec3::new(2.0, 0.0, -1.0)) * Mat4::from_scale(Vec3::splat(0.5));
    assert!(s.instances[0].world_from_object.abs_diff_eq(expected, 1e-6));
    // The OBJ has no lights; the default light its loader would add does not come along.
    assert_eq!(s.lights.len(), 1);
    assert!(
        report.warnings.iter().all(|w| !w.contains("unused")),
        "{:?}",
        report.warnings
    );
}

#[test]
fn a_gltf_brings_its_materials_and_lights_unless_told_not_to() {
    let gltf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/refs/diffuse_only/diffuse_only.gltf");
    let dir = tempfile::tempdir().unwrap();
    let rel = gltf.canonicalize().unwrap();
    let text = format!(
        "{HEAD}\n[[include]]\nfile = {:?}\nlights = false\n",
        rel.to_str().unwrap()
    );
    let (s, _) = load(&write(dir.path(), "g.toml", &text)).unwrap();
    assert!(
        s.materials.len() > 1,
        "the glTF's materials are added after `red`"
    );
    assert!(
        s.material_names[1..]
            .iter()
            .all(|n| n.contains("diffuse_only.gltf:")),
        "{:?}",
        s.material_names
    );
    assert!(s.meshes.iter().all(|m| m.materials.iter().all(|&i| i >= 1)));
    assert!(s.instances.len() >= 4, "floor and three spheres");
    assert_eq!(
        s.lights.len(),
        1,
        "lights = false keeps only this file's light"
    );
    assert!(matches!(s.materials[1], Material::Diffuse { .. }));

    let text = format!(
        "{HEAD}\n[[include]]\nfile = {:?}\ntransform = {{ translate = [0, 1, 0] }}\n",
        rel.to_str().unwrap()
    );
    let (s, _) = load(&write(dir.path(), "h.toml", &text)).unwrap();
    let Some(Light::Point { position, .. }) = s.lights.get(1) else {
        panic!("{:?}", s.lights)
    };
    // The glTF's light at (−3, 6, 4), moved up by one.
    assert!(
        (*position - Vec3::new(-3.0, 7.0, 4.0)).length() < 1e-4,
        "{position:?}"
    );
}

fn refused(dir: &Path, include: &str) -> String {
    let path = write(dir, "bad.toml", &format!("{HEAD}\n{include}"));
    match load(&path) {
        Err(e @ SceneError::Invalid { .. }) => e.to_string(),
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn bad_includes_are_refused_with_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "cube.obj", CUBE_OBJ);
    let line = HEAD.lines().count() + 3;
    let e = refused(d, "[[include]]\nfile = \"missing.obj\"\n");
    assert!(
        e.contains(&format!("bad.toml:{line}:")) && e.contains("missing.obj"),
        "{e}"
    );
    let e = refused(d, "[[include]]\nfile = \"cube.obj\"\nmaterial = \"blue\"\n");
    assert!(e.contains("unknown material `blue`"), "{e}");
    let e = refused(d, "[[include]]\nfile = \"cube.obj\"\ncolour = 1\n");
    assert!(e.contains("unknown field `colour`"), "{e}");
    // A file that includes itself stops at the depth limit instead of recursing forever.
    let e = refused(d, "[[include]]\nfile = \"bad.toml\"\n");
    assert!(e.contains("nest deeper than"), "{e}");
    // Analytic shapes cannot follow a transform.
    write(
        d,
        "ball.toml",
        &format!(
            "{HEAD}\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"red\"\n"
        ),
    );
    let e = refused(
        d,
        "[[include]]\nfile = \"ball.toml\"\ntransform = { translate = [1, 0, 0] }\n",
    );
    assert!(e.contains("cannot be transformed"), "{e}");
}
