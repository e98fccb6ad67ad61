//! Area lights, emissive materials and environment maps in the native TOML format.

use prism_core::{Environment, Light, Wrap};
use prism_math::{Rgb, Vec3};
use prism_scene::{SceneError, load, parse_toml};
use std::io::Cursor;
use std::path::Path;

const CAMERA: &str = "\
[camera]
position = [0, 1, 5]
look_at = [0, 1, 0]
fov_y = 40
";

fn parse(text: &str) -> Result<prism_scene::Scene, String> {
    parse_toml(text, Path::new("t.toml"))
        .map(|(s, _)| s)
        .map_err(|e| e.to_string())
}

/// The error of a scene that must not load, with its line.
fn error(text: &str) -> (String, Option<usize>) {
    match parse_toml(text, Path::new("bad.toml")) {
        Err(e @ SceneError::Invalid { line, .. }) => (e.to_string(), line),
        other => panic!("expected an error, got {other:?}"),
    }
}

/// A Radiance HDR image of `w × h` texels from `f(x, y)`.
fn hdr(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> Vec<u8> {
    let img = image::Rgb32FImage::from_fn(w, h, |x, y| image::Rgb(f(x, y)));
    let mut out = Vec::new();
    image::DynamicImage::ImageRgb32F(img)
        .write_to(&mut Cursor::new(&mut out), image::ImageFormat::Hdr)
        .unwrap();
    out
}

#[test]
fn area_lights_in_radiance_units() {
    let s = parse(&format!(
        "{CAMERA}
[[lights]]
type = \"sphere\"
center = [0, 3, 0]
radius = 0.5
radiance = 10

[[lights]]
type = \"rect\"
corner = [-1, 2, -1]
edge_u = [2, 0, 0]
edge_v = [0, 0, 2]
color = [1, 0.5, 0.25]
radiance = 4

[[lights]]
type = \"disk\"
center = [0, 2, 0]
normal = [0, -2, 0]
radius = 0.25
radiance = 2
"
    ))
    .unwrap();
    assert_eq!(
        s.lights,
        [
            Light::Sphere {
                center: Vec3::new(0.0, 3.0, 0.0),
                radius: 0.5,
                radiance: Rgb::splat(10.0),
            },
            Light::Rect {
                corner: Vec3::new(-1.0, 2.0, -1.0),
                edge_u: Vec3::new(2.0, 0.0, 0.0),
                edge_v: Vec3::new(0.0, 0.0, 2.0),
                radiance: Rgb::new(4.0, 2.0, 1.0),
            },
            Light::Disk {
                center: Vec3::new(0.0, 2.0, 0.0),
                normal: Vec3::NEG_Y,
                radius: 0.25,
                radiance: Rgb::splat(2.0),
            },
        ]
    );
}

#[test]
fn materials_may_emit() {
    let s = parse(&format!(
        "{CAMERA}
[materials.lamp]
type = \"diffuse\"
color = [0.8, 0.8, 0.8]
emission = [5, 4, 3]

[materials.plain]
type = \"mirror\"
emission = [0, 0, 0]

[materials.glow]
type = \"dielectric\"
ior = 1.5
emission = [0, 1, 0]

[[shapes]]
type = \"triangle\"
vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
material = \"lamp\"

[[shapes]]
type = \"sphere\"
center = [0, 0, 0]
radius = 1
material = \"plain\"

[[shapes]]
type = \"sphere\"
center = [3, 0, 0]
radius = 1
material = \"glow\"
"
    ))
    .unwrap();
    assert_eq!(
        s.emission,
        [Rgb::new(5.0, 4.0, 3.0), Rgb::BLACK, Rgb::new(0.0, 1.0, 0.0)]
    );
    // Without any `emission` the list stays empty (nothing emits).
    let s = parse(&format!(
        "{CAMERA}\n[materials.a]\ntype = \"mirror\"\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"a\"\n"
    ))
    .unwrap();
    assert!(s.emission.is_empty());
}

#[test]
fn an_environment_map_is_read_relative_to_the_scene_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("maps")).unwrap();
    std::fs::write(
        dir.path().join("maps/sky.hdr"),
        hdr(8, 4, |x, y| [x as f32, y as f32 * 100.0, 0.5]),
    )
    .unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        format!("{CAMERA}\n[environment]\nmap = \"maps/sky.hdr\"\nscale = [1, 2, 0.5]\n"),
    )
    .unwrap();
    let (s, report) = load(&scene).unwrap();
    assert_eq!(
        s.environment,
        Environment::Map {
            texture: 0,
            scale: Rgb::new(1.0, 2.0, 0.5),
        }
    );
    let t = &s.textures[0];
    assert_eq!(
        (t.width(), t.height(), t.wrap_s, t.wrap_t),
        (8, 4, Wrap::Repeat, Wrap::Clamp)
    );
    // High dynamic range survives (RGBE keeps ~1% precision).
    assert!(
        (t.texel(7, 3)[1] - 300.0).abs() < 3.0,
        "{:?}",
        t.texel(7, 3)
    );
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.contains("only the `cook` integrator")),
        "{:?}",
        report.warnings
    );
    // A uniform scale.
    std::fs::write(
        &scene,
        format!("{CAMERA}\n[environment]\nmap = \"maps/sky.hdr\"\nscale = 3\n"),
    )
    .unwrap();
    let (s, _) = load(&scene).unwrap();
    assert!(matches!(s.environment, Environment::Map { scale, .. } if scale == Rgb::splat(3.0)));
}

#[test]
fn bad_environment_maps_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    let load_with = |map_file: Option<&[u8]>, env: &str| {
        if let Some(bytes) = map_file {
            std::fs::write(dir.path().join("sky.hdr"), bytes).unwrap();
        }
        std::fs::write(&scene, format!("{env}\n{CAMERA}")).unwrap();
        load(&scene).map(|_| ()).unwrap_err().to_string()
    };
    let e = load_with(None, "[environment]\nmap = \"missing.hdr\"\n");
    assert!(
        e.contains("missing.hdr") && e.contains("cannot read it"),
        "{e}"
    );
    let e = load_with(
        Some(b"#?RADIANCE\nnot really"),
        "[environment]\nmap = \"sky.hdr\"\n",
    );
    assert!(e.contains("sky.hdr") && e.contains("cannot"), "{e}");
    // A header that claims 100000 rows: refused before any texel is allocated.
    let huge = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 4\n";
    let e = load_with(Some(huge), "[environment]\nmap = \"sky.hdr\"\n");
    assert!(e.contains("sky.hdr") && e.contains("at most 16384"), "{e}");
    let ok = hdr(2, 1, |_, _| [1.0; 3]);
    let e = load_with(Some(&ok), "[environment]\nmap = \"sky.hdr\"\nscale = -1\n");
    assert!(e.contains("scale must be ≥ 0"), "{e}");
    let e = load_with(Some(&ok), "[environment]\nmap = \"sky.hdr\"\nrotate = 3\n");
    assert!(e.contains("unknown field `rotate`"), "{e}");
    let e = load_with(
        Some(&ok),
        "background = [1, 1, 1]\n[environment]\nmap = \"sky.hdr\"\n",
    );
    assert!(e.contains("not both"), "{e}");
}

#[test]
fn bad_area_lights_and_emission_are_errors_with_their_line() {
    let light = |body: &str| error(&format!("{CAMERA}\n[[lights]]\n{body}"));
    let (e, line) = light("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 0\nradiance = 1\n");
    assert!(e.contains("light 1 (sphere): radius must be > 0"), "{e}");
    assert_eq!(line, Some(9));
    let (e, _) = light("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nradiance = -2\n");
    assert!(e.contains("radiance must be ≥ 0"), "{e}");
    let (e, _) = light("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nintensity = 2\n");
    assert!(e.contains("unknown field `intensity`"), "{e}");
    let (e, _) = light(
        "type = \"rect\"\ncorner = [0, 0, 0]\nedge_u = [1, 0, 0]\nedge_v = [2, 0, 0]\nradiance = 1\n",
    );
    assert!(
        e.contains("light 1 (rect): edge_u") && e.contains("not parallel"),
        "{e}"
    );
    let (e, _) = light(
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 0, 0]\nradius = 1\nradiance = 1\n",
    );
    assert!(e.contains("normal must be a non-zero direction"), "{e}");
    let (e, _) = light("type = \"tube\"\n");
    assert!(e.contains("\"sphere\", \"rect\", \"disk\""), "{e}");
    let (e, line) = error(&format!(
        "{CAMERA}\n[materials.lamp]\ntype = \"diffuse\"\ncolor = [1, 1, 1]\nemission = [1, -1, 0]\n"
    ));
    assert!(
        e.contains("material `lamp` (diffuse): emission must be ≥ 0") && e.contains("green"),
        "{e}"
    );
    assert_eq!(line, Some(9));
    let (e, _) = error(&format!(
        "{CAMERA}\n[materials.lamp]\ntype = \"mirror\"\nemission = [1, nan, 0]\n"
    ));
    assert!(e.contains("nan"), "{e}");
}
