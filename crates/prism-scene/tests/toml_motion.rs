//! Motion in the native format: `[camera] shutter` and `motion = [...]` keyframes on the
//! camera, shapes, meshes and includes, and the errors for bad keys.

use prism_core::{Motion, MotionTarget};
use prism_math::{Mat4, Quat, Vec3};
use prism_scene::{Scene, SceneError, load, parse_toml};
use std::path::Path;

/// Ends inside `[camera]`, so that camera keys can follow.
const HEAD: &str = r#"
[materials.white]
type = "diffuse"
color = [0.8, 0.8, 0.8]

[[lights]]
type = "point"
position = [0, 5, 5]
intensity = 50

[camera]
position = [0, 1, 5]
look_at = [0, 1, 0]
fov_y = 40
shutter = [0, 0.5]
"#;

fn parse(text: &str) -> Scene {
    parse_toml(text, Path::new("m.toml"))
        .unwrap_or_else(|e| panic!("{e}"))
        .0
}

fn motion_of(scene: &Scene, target: MotionTarget) -> &Motion {
    scene
        .motion
        .iter()
        .find(|m| m.target == target)
        .unwrap_or_else(|| panic!("no motion for {target:?}: {:?}", scene.motion))
}

#[test]
fn shutter_and_keys_on_the_camera_a_sphere_and_a_mesh() {
    let text = format!(
        r#"{HEAD}
motion = [
  {{ time = 0 }},
  {{ time = 0.5, position = [1, 1, 5], look_at = [1, 1, 0] }},
]

[[shapes]]
type = "sphere"
center = [0, 1, 0]
radius = 0.5
material = "white"
motion = [{{ time = 0, translate = [0, 0, 0] }}, {{ time = 0.5, translate = [2, 0, 0] }}]

[[shapes]]
type = "mesh"
positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
triangles = [[0, 1, 2]]
material = "white"
motion = [
  {{ time = 0, translate = [0, 0, -1] }},
  {{ time = 0.25, translate = [1, 0, -1], rotate_degrees = [0, 90, 0], scale = 2 }},
]
"#
    );
    let s = parse(&text);
    assert_eq!((s.camera.shutter_open, s.camera.shutter_close), (0.0, 0.5));
    assert_eq!(s.motion.len(), 3);
    let cam = motion_of(&s, MotionTarget::Camera);
    assert_eq!(cam.keys.len(), 2);
    assert!(
        cam.keys[0]
            .matrix()
            .abs_diff_eq(s.camera.world_from_camera, 1e-5)
    );
    let moved = Mat4::from_translation(Vec3::X) * s.camera.world_from_camera;
    assert!(cam.keys[1].matrix().abs_diff_eq(moved, 1e-5));
    let sphere = motion_of(&s, MotionTarget::Shape(0));
    assert_eq!(sphere.keys[1].translation, Vec3::new(2.0, 0.0, 0.0));
    assert_eq!(sphere.keys[1].time, 0.5);
    let mesh = motion_of(&s, MotionTarget::Instance(0));
    let k = mesh.keys[1];
    assert_eq!(
        (k.time, k.translation, k.scale),
        (0.25, Vec3::new(1.0, 0.0, -1.0), Vec3::splat(2.0))
    );
    assert!(
        k.rotation
            .angle_between(Quat::from_rotation_y(90f32.to_radians()))
            < 1e-3
    );
    // The key is the same placement `transform` would give with the same values.
    let same = format!(
        "{HEAD}\n[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\n\
         triangles = [[0, 1, 2]]\nmaterial = \"white\"\ntransform = {{ translate = [1, 0, -1], \
         rotate_degrees = [0, 90, 0], scale = 2 }}\n"
    );
    let m = parse(&same).instances[0].world_from_object;
    assert!(k.matrix().abs_diff_eq(m, 1e-5));
}

#[test]
fn without_shutter_or_motion_nothing_moves() {
    let text = HEAD.replace("shutter = [0, 0.5]\n", "");
    let s = parse(&text);
    assert!(s.motion.is_empty());
    assert_eq!((s.camera.shutter_open, s.camera.shutter_close), (0.0, 0.0));
}

const CUBE_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

/// A moving include moves every included instance; a spinning include about an offset
/// instance is followed along its arc (sampled keys), not cut short along the chord.
#[test]
fn a_moving_include_moves_its_instances_and_nested_motion_composes() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cube.obj"), CUBE_OBJ).unwrap();
    // An inner file that places the cube at x = 2 and slides it up by 1 over [0, 1].
    let inner = format!(
        "{HEAD}\n[[include]]\nfile = \"cube.obj\"\nmaterial = \"white\"\nmotion = [{{ time = 0, \
         translate = [2, 0, 0] }}, {{ time = 1, translate = [2, 1, 0] }}]\n"
    );
    std::fs::write(dir.path().join("inner.toml"), inner).unwrap();
    let outer = format!(
        "{HEAD}\n[[include]]\nfile = \"inner.toml\"\nmaterial = \"white\"\nmotion = [{{ time = 0 \
         }}, {{ time = 1, rotate_degrees = [0, 90, 0] }}]\n"
    );
    let path = dir.path().join("outer.toml");
    std::fs::write(&path, outer).unwrap();
    let (s, _) = load(&path).unwrap();
    let m = motion_of(&s, MotionTarget::Instance(0));
    assert!(m.keys.len() >= 9, "{} keys", m.keys.len());
    for i in 0..=10 {
        let t = i as f32 / 10.0;
        let expected = Mat4::from_rotation_y(t * 90f32.to_radians())
            * Mat4::from_translation(Vec3::new(2.0, t, 0.0));
        let got = m.at(t).matrix();
        let (p, q) = (
            got.transform_point3(Vec3::ZERO),
            expected.transform_point3(Vec3::ZERO),
        );
        assert!((p - q).length() < 0.02, "t {t}: {p:?} vs {q:?}");
    }
}

/// Parses `text` (HEAD + extra) and returns "line:column: message".
fn refused(extra: &str) -> String {
    let text = format!("{HEAD}{extra}");
    match parse_toml(&text, Path::new("bad.toml")) {
        Err(SceneError::Invalid {
            line,
            column,
            message,
            ..
        }) => format!("{}:{}: {message}", line.unwrap_or(0), column.unwrap_or(0)),
        other => panic!("expected Invalid, got {other:?}"),
    }
}

/// The 1-based line of `needle` in HEAD + `extra`.
fn line_of(extra: &str, needle: &str) -> usize {
    let text = format!("{HEAD}{extra}");
    text[..text.find(needle).unwrap()].matches('\n').count() + 1
}

#[test]
fn bad_motion_is_refused_with_the_line_and_what_is_wrong() {
    let sphere =
        "\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 1, 0]\nradius = 0.5\nmaterial = \"white\"\n";
    let mesh = "\n[[shapes]]\ntype = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\n\
                triangles = [[0, 1, 2]]\nmaterial = \"white\"\n";
    let cases = [
        (
            format!("{sphere}motion = [{{ time = 1 }}, {{ time = 0.5 }}]\n"),
            "time = 0.5",
            "motion key times must increase, but 0.5 follows 1",
        ),
        (
            format!("{sphere}motion = [{{ time = 0, rotate_degrees = [0, 1, 0] }}]\n"),
            "motion = ",
            "analytic shapes move by translation only",
        ),
        (
            format!("{sphere}motion = []\n"),
            "motion = ",
            "motion needs at least one key",
        ),
        (
            format!("{sphere}motion = [{{ time = 0, translat = [1, 0, 0] }}]\n"),
            "translat",
            "unknown field `translat`",
        ),
        (
            format!("{sphere}motion = [{{ translate = [1, 0, 0] }}]\n"),
            "{ translate",
            "missing field `time`",
        ),
        (
            format!("{mesh}transform = {{ scale = 2 }}\nmotion = [{{ time = 0 }}]\n"),
            "motion = ",
            "give either transform or motion, not both",
        ),
        (
            format!("{mesh}motion = [{{ time = 0, scale = [1, 0, 1] }}]\n"),
            "[1, 0, 1]",
            "scale must not be 0 on any axis",
        ),
    ];
    for (extra, needle, message) in cases {
        let got = refused(&extra);
        assert!(got.contains(message), "{got:?} should say {message:?}");
        let line: usize = got.split(':').next().unwrap().parse().unwrap();
        assert_eq!(line, line_of(&extra, needle), "{got}");
    }
    // The camera: shutter order and degenerate keys.
    let bad_shutter = HEAD.replace("shutter = [0, 0.5]", "shutter = [1, 0.5]");
    let e = parse_toml(&bad_shutter, Path::new("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.toml:15:11") && e.contains("open ≤ close"),
        "{e}"
    );
    let e = refused("motion = [{ time = 0, look_at = [0, 1, 5] }]\n");
    assert!(
        e.contains("[camera]: motion key 0: position [0, 1, 5], look_at [0, 1, 5]"),
        "{e}"
    );
}

/// `--time` and `--shutter` (load options) apply to a TOML scene's camera too.
#[test]
fn load_options_replace_the_shutter_of_a_toml_scene() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.toml");
    let text = format!(
        "{HEAD}\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 1, 0]\nradius = 0.5\nmaterial = \
         \"white\"\nmotion = [{{ time = 0 }}, {{ time = 2, translate = [1, 0, 0] }}]\n"
    );
    std::fs::write(&path, text).unwrap();
    let with = |time, shutter| {
        let options = prism_scene::LoadOptions {
            time,
            shutter,
            ..Default::default()
        };
        prism_scene::load_with(&path, &options)
            .map(|(s, _)| (s.camera.shutter_open, s.camera.shutter_close))
    };
    assert_eq!(with(None, None).unwrap(), (0.0, 0.5));
    assert_eq!(with(Some(1.0), Some([-0.25, 0.25])).unwrap(), (0.75, 1.25));
    assert_eq!(with(None, Some([0.0, 2.0])).unwrap(), (0.0, 2.0));
    assert_eq!(with(Some(1.5), None).unwrap(), (1.5, 1.5));
    let e = with(None, Some([1.0, 0.0])).unwrap_err().to_string();
    assert!(e.contains("s.toml") && e.contains("open ≤ close"), "{e}");
    let e = with(Some(f32::NAN), None).unwrap_err().to_string();
    assert!(e.contains("frame time must be finite"), "{e}");
}
