//! The analytic check of the foundation: a diffuse plane under one point light, rendered by
//! the `prism` binary to OpenEXR, matches `L = ρ/π · I · cosθ / d²` at every pixel centre.

use std::f64::consts::PI;
use std::process::Command;

const RHO: [f64; 3] = [0.8, 0.5, 0.2];
const LIGHT: [f64; 3] = [0.7, 2.0, -0.4];
const INTENSITY: [f64; 3] = [12.0, 25.0, 40.0];
const EYE: [f64; 3] = [0.2, 3.0, 0.5];
const TARGET: [f64; 3] = [0.0, 0.0, 0.0];
const FOV_Y_DEG: f64 = 70.0;
const W: usize = 64;
const H: usize = 40;

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

/// The expected radiance at the centre of pixel (x, y), computed independently of Prism in
/// f64: the pinhole ray of the scene's camera, its hit on y = 0, and the closed form.
fn expected(x: usize, y: usize) -> [f64; 3] {
    let forward = normalize(sub(TARGET, EYE));
    let right = normalize(cross(forward, [0.0, 1.0, 0.0]));
    let up = cross(right, forward);
    let tan = (FOV_Y_DEG.to_radians() / 2.0).tan();
    let sx = (2.0 * (x as f64 + 0.5) / W as f64 - 1.0) * tan * (W as f64 / H as f64);
    let sy = (1.0 - 2.0 * (y as f64 + 0.5) / H as f64) * tan;
    let d: [f64; 3] = std::array::from_fn(|i| forward[i] + sx * right[i] + sy * up[i]);
    let t = -EYE[1] / d[1];
    let p: [f64; 3] = std::array::from_fn(|i| EYE[i] + t * d[i]);
    let to = sub(LIGHT, p);
    let d2 = dot(to, to);
    let cos = to[1] / d2.sqrt();
    std::array::from_fn(|c| RHO[c] / PI * INTENSITY[c] * cos / d2)
}

#[test]
fn diffuse_plane_under_a_point_light_matches_the_closed_form_in_the_exr() {
    let dir = tempfile::tempdir().unwrap();
    let scene = format!(
        r#"
[camera]
position = {EYE:?}
look_at = {TARGET:?}
fov_y = {FOV_Y_DEG}

[materials.paper]
type = "diffuse"
color = {RHO:?}

[[lights]]
type = "point"
position = {LIGHT:?}
color = [{}, {}, 1.0]
intensity = {}

[[shapes]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "paper"
"#,
        INTENSITY[0] / INTENSITY[2],
        INTENSITY[1] / INTENSITY[2],
        INTENSITY[2],
    );
    std::fs::write(dir.path().join("plane.toml"), scene).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_prism"))
        .current_dir(dir.path())
        .args(["render", "plane.toml", "-o", "plane.exr"])
        .args(["--width", &W.to_string(), "--height", &H.to_string()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(dir.path().join("plane.exr"))
        .unwrap()
        .into_rgb32f();
    assert_eq!((img.width() as usize, img.height() as usize), (W, H));
    let mut worst = 0.0f64;
    for y in 0..H {
        for x in 0..W {
            let got = img.get_pixel(x as u32, y as u32).0;
            let want = expected(x, y);
            for c in 0..3 {
                worst = worst.max((got[c] as f64 - want[c]).abs() / want[c]);
            }
        }
    }
    assert!(worst < 1e-4, "worst relative error {worst:e}");
    eprintln!("diffuse plane: worst relative error {worst:e} over {W}×{H} pixels");
}
