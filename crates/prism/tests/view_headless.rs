//! `prism view --headless`: scripted frames accumulate exactly as `prism render` samples, and
//! restart when the camera or the view changes.
//!
//! Tolerance: none. A viewer frame after N unchanged frames holds samples 0..N of every pixel,
//! added in the same order as one `prism render --spp N` pass, so the linear files are equal
//! byte for byte (and so are the PNGs).

use std::path::Path;
use std::process::{Command, Output};

const SIZE: [&str; 4] = ["--width", "64", "--height", "40"];

fn prism(dir: &Path, args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_prism"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "prism {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn bytes(dir: &Path, f: &str) -> Vec<u8> {
    std::fs::read(dir.join(f)).unwrap()
}

/// The built-in scene with its camera replaced.
fn scene_with_camera(dir: &Path, position: &str, look_at: &str) -> String {
    let text = include_str!("../../../scenes/whitted-classic.toml");
    let start = text.find("[camera]").unwrap();
    let end = start + text[start..].find("fov_y").unwrap();
    let moved = format!(
        "{}[camera]\nposition = {position}\nlook_at = {look_at}\nup = [0, 1, 0]\n{}",
        &text[..start],
        &text[end..]
    );
    let path = dir.join("moved.toml");
    std::fs::write(&path, moved).unwrap();
    path.display().to_string()
}

#[test]
fn accumulated_frames_equal_prism_render_with_as_many_samples() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut args = vec!["view", "--headless", "--frames", "4"];
    args.extend(SIZE);
    args.extend(["--dump-frame", "3", "v4.pfm", "--dump-frame", "3", "v4.png"]);
    args.extend(["--dump-frame", "1", "v2.pfm"]);
    prism(d, &args);
    for (spp, name) in [("4", "r4"), ("2", "r2")] {
        let mut r = vec!["render", "--spp", spp, "-o"];
        let file = format!("{name}.pfm");
        r.push(&file);
        r.extend(SIZE);
        prism(d, &r);
    }
    let mut r = vec!["render", "--spp", "4", "-o", "r4.png"];
    r.extend(SIZE);
    prism(d, &r);
    assert_eq!(bytes(d, "v4.pfm"), bytes(d, "r4.pfm"));
    assert_eq!(bytes(d, "v2.pfm"), bytes(d, "r2.pfm"));
    assert_eq!(bytes(d, "v4.png"), bytes(d, "r4.png"));
    assert_ne!(bytes(d, "v2.pfm"), bytes(d, "v4.pfm"));
}

#[test]
fn moving_the_camera_restarts_and_matches_a_render_from_there() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let script = "# frames 0-1 at the scene camera, then a look-at and four frames there\n\
                  2 look-at 1.5 2.2 6.0 0.3 0.8 0.0\n\
                  6 move 0.3 0 0\n";
    std::fs::write(d.join("s.txt"), script).unwrap();
    let mut args = vec!["view", "--headless", "--script", "s.txt", "--frames", "7"];
    args.extend(SIZE);
    args.extend([
        "--dump-frame",
        "1",
        "before.pfm",
        "--dump-frame",
        "5",
        "after.pfm",
    ]);
    args.extend(["--dump-frame", "6", "moved.pfm"]);
    let out = prism(d, &args);
    assert!(String::from_utf8_lossy(&out.stdout).contains("7 frames at 64×40"));
    let scene = scene_with_camera(d, "[1.5, 2.2, 6.0]", "[0.3, 0.8, 0.0]");
    let mut r = vec!["render", scene.as_str(), "--spp", "4", "-o", "r.pfm"];
    r.extend(SIZE);
    prism(d, &r);
    assert_ne!(
        bytes(d, "before.pfm"),
        bytes(d, "after.pfm"),
        "the camera moved"
    );
    assert_eq!(bytes(d, "after.pfm"), bytes(d, "r.pfm"));
    assert_ne!(bytes(d, "moved.pfm"), bytes(d, "after.pfm"));
}

#[test]
fn switching_to_a_debug_view_restarts_and_matches_render_integrator() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("s.txt"), "1 integrator normals\n3 key Tab\n").unwrap();
    let mut args = vec!["view", "--headless", "--script", "s.txt", "--frames", "4"];
    args.extend(SIZE);
    args.extend(["--dump-frame", "2", "n.pfm", "--dump-frame", "3", "a.pfm"]);
    prism(d, &args);
    let mut r = vec![
        "render",
        "--integrator",
        "normals",
        "--spp",
        "2",
        "-o",
        "r.pfm",
    ];
    r.extend(SIZE);
    prism(d, &r);
    assert_eq!(bytes(d, "n.pfm"), bytes(d, "r.pfm"));
    let mut r = vec!["render", "--integrator", "albedo", "-o", "ra.pfm"];
    r.extend(SIZE);
    prism(d, &r);
    // Tab went on to albedo: one jittered sample, so close to (not equal to) the centre render.
    assert_ne!(bytes(d, "a.pfm"), bytes(d, "n.pfm"));
    assert_eq!(bytes(d, "a.pfm").len(), bytes(d, "ra.pfm").len());
}

#[test]
fn no_display_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_prism"))
        .current_dir(dir.path())
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .args(["view", "--frames", "1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no display") && err.contains("prism render") && err.contains("--headless"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_scripts_fail_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("s.txt"), "0 fly away\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_prism"))
        .current_dir(d)
        .args(["view", "--headless", "--script", "s.txt"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("s.txt") && err.contains("line 1") && err.contains("`fly`"),
        "{err}"
    );
}

/// The `frame N: …` lines of a `--verbose` run.
fn frame_lines(stdout: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(stdout)
        .lines()
        .filter(|l| l.starts_with("frame "))
        .map(str::to_string)
        .collect()
}

/// `spp N` of a verbose frame line.
fn spp_of(line: &str) -> u32 {
    let rest = &line[line.find("spp ").unwrap() + 4..];
    rest[..rest.find(',').unwrap()].parse().unwrap()
}

/// The default scene's camera (scenes/whitted-classic.toml): position, look-at, fov_y.
const EYE: [f64; 3] = [0.0, 1.6, 6.5];
const TARGET: [f64; 3] = [0.2, 0.9, -1.0];
const FOV_Y_DEG: f64 = 40.0;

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
fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}
fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [0, 1, 2].map(|i| a[i].as_f64().unwrap())
}

/// The camera's (right, up, forward) basis, as `View::look_at` builds it.
fn basis() -> [[f64; 3]; 3] {
    let f = unit(sub(TARGET, EYE));
    let r = unit(cross(f, [0.0, 1.0, 0.0]));
    [r, cross(r, f), f]
}

#[test]
fn lens_keys_click_to_focus_and_cook_key_restart_and_show() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (x, y) = (40u32, 30u32);
    // 0-1 accumulate; 2 opens the lens; 3 rests; 4 focuses on pixel (x, y); 5 rests; 6 the
    // cook key; 7 back to whitted; 8 closes the lens in halvings; 9 rests.
    let script = format!(
        "2 key ]\n4 click {x} {y}\n6 key C\n7 key C\n8 key [\n8 key [\n8 key [\n8 key [\n\
         8 key [\n"
    );
    std::fs::write(d.join("s.txt"), script).unwrap();
    let mut args = vec![
        "view",
        "--headless",
        "--verbose",
        "--script",
        "s.txt",
        "--frames",
        "10",
    ];
    args.extend(SIZE);
    let out = prism(d, &args);
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let lines = frame_lines(&out.stdout);
    assert_eq!(lines.len(), 10, "{stdout}");
    let spp: Vec<u32> = lines.iter().map(|l| spp_of(l)).collect();
    // Every change restarts the accumulation; rest frames add a sample.
    assert_eq!(spp, [1, 2, 1, 2, 1, 2, 1, 1, 1, 2], "{stdout}");
    assert!(lines[1].contains("whitted") && lines[1].contains("pinhole"));
    assert!(lines[2].contains("aperture"), "{}", lines[2]);
    assert!(lines[6].contains("cook") && lines[7].contains("whitted"));
    // Four halvings of the first step (0.5 % of the scene's size), then a pinhole.
    assert!(
        lines[8].contains("pinhole") && lines[7].contains("aperture"),
        "{stdout}"
    );

    // The focus is the depth of the pixel's first hit along the view axis, and the overlay
    // line (in the verbose line) shows it.
    let focus: f64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("focus "))
        .and_then(|l| l.split_whitespace().next())
        .expect("a focus line")
        .parse()
        .unwrap();
    let pixel = format!("{x},{y}");
    let ex = Command::new(env!("CARGO_BIN_EXE_prism"))
        .args(["explain", "--pixel", &pixel, "--json"])
        .args(SIZE)
        .output()
        .unwrap();
    let tree: serde_json::Value = serde_json::from_slice(&ex.stdout).unwrap();
    let hit = vec3(&tree["tree"]["hit"]["point"]);
    let depth = dot(sub(hit, EYE), basis()[2]);
    let ray_length = tree["tree"]["hit"]["t"].as_f64().unwrap();
    assert!((focus - depth).abs() < 1e-3 * depth, "{focus} vs {depth}");
    assert!(
        ray_length - depth > 1e-2,
        "a pixel off the axis, so depth and distance differ: {ray_length} vs {depth}"
    );
    let shown: f64 = lines[4][lines[4].find("focus ").unwrap() + 6..]
        .split(|c: char| c == ',' || c == ')' || c.is_whitespace())
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((shown - focus).abs() < 2e-3, "{}", lines[4]);
}

#[test]
fn ctrl_click_draws_the_tree_over_the_picture_and_prints_prism_explain() {
    use prism_cpu::integrator::explain::{Outcome, TermSource};
    const W: u32 = 160;
    const H: u32 = 100;
    // A pixel whose tree goes through the clear glass ball: refraction, reflection and shadow
    // rays.
    let mut core = prism_cpu::CpuCore::new();
    prism_render::RenderSystem::upload_scene(&prism_scene::builtin_default(), &mut core).unwrap();
    let settings = prism_core::RenderSettings::default();
    let (x, y) = (0..H)
        .step_by(4)
        .flat_map(|y| (0..W).step_by(4).map(move |x| (x, y)))
        .find(|&(x, y)| {
            let e = core.explain_pixel(&settings, W, H, x, y, 0).unwrap();
            let kinds: Vec<_> = e.root.walk().iter().map(|n| n.kind).collect();
            let glass = matches!(&e.root.outcome, Outcome::Hit(h)
                if matches!(h.surface, prism_cpu::integrator::explain::Surface::Shape { index: 1, .. }));
            let shadows = e.root.walk().iter().any(|n| {
                n.hit().is_some_and(|h| {
                    h.terms
                        .iter()
                        .any(|t| matches!(t.source, TermSource::Direct(_)))
                })
            });
            glass && shadows && kinds.contains(&prism_core::RayKind::Refraction)
        })
        .expect("a pixel on the glass ball");

    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let script = format!("1 grab before.png\n1 click {x} {y} ctrl\n1 grab after.png\n");
    std::fs::write(d.join("s.txt"), script).unwrap();
    let (ws, hs) = (W.to_string(), H.to_string());
    let size = ["--width", ws.as_str(), "--height", hs.as_str()];
    let mut args = vec![
        "view",
        "--headless",
        "--no-overlay",
        "--script",
        "s.txt",
        "--frames",
        "2",
    ];
    args.extend(size);
    let out = prism(d, &args);
    let viewer = String::from_utf8_lossy(&out.stdout).to_string();
    let pixel = format!("{x},{y}");
    let mut e = vec!["explain", "--pixel", pixel.as_str()];
    e.extend(size);
    let text = String::from_utf8_lossy(&prism(d, &e).stdout).to_string();
    // The viewer prints exactly what `prism explain` prints, then its closing summary line.
    let (printed, summary) = viewer.trim_end().rsplit_once('\n').unwrap();
    assert!(summary.contains("2 frames at 160×100"), "{summary}");
    assert_eq!(printed, text.trim_end());

    // Every pixel the tree changed lies on a projected ray (or the primary hit's cross), in a
    // ray kind's colour; and the projected rays are drawn.
    e.push("--json");
    let tree: serde_json::Value = serde_json::from_slice(&prism(d, &e).stdout).unwrap();
    let [right, up, fwd] = basis();
    let tan_half = (0.5 * FOV_Y_DEG).to_radians().tan();
    let aspect = W as f64 / H as f64;
    let project = |p: [f64; 3]| -> (f64, f64) {
        let c = sub(p, EYE);
        let z = dot(c, fwd);
        let nx = dot(c, right) / (z * tan_half * aspect);
        let ny = dot(c, up) / (z * tan_half);
        ((0.5 + 0.5 * nx) * W as f64, (0.5 - 0.5 * ny) * H as f64)
    };
    let depth = |p: [f64; 3]| dot(sub(p, EYE), fwd);
    // Segments in pixels (clipped to the near plane z = 1e-3), and the cross's centre.
    let mut segments: Vec<((f64, f64), (f64, f64))> = Vec::new();
    let mut cross_at = None;
    let mut shadow_rays = 0;
    fn walk<'a>(n: &'a serde_json::Value, out: &mut Vec<&'a serde_json::Value>) {
        out.push(n);
        for t in n["hit"]["terms"].as_array().into_iter().flatten() {
            if t["ray"].is_object() {
                walk(&t["ray"], out);
            }
        }
    }
    let mut nodes = Vec::new();
    walk(&tree["tree"], &mut nodes);
    let mut add = |a: [f64; 3], b: [f64; 3]| {
        let (za, zb) = (depth(a), depth(b));
        let near = 1e-3;
        if za < near && zb < near {
            return;
        }
        let lerp = |p: [f64; 3], q: [f64; 3], t: f64| [0, 1, 2].map(|i| p[i] + t * (q[i] - p[i]));
        let (a, b) = if za < near {
            (lerp(a, b, (near - za) / (zb - za)), b)
        } else if zb < near {
            (a, lerp(b, a, (near - zb) / (za - zb)))
        } else {
            (a, b)
        };
        segments.push((project(a), project(b)));
    };
    for n in &nodes {
        let origin = vec3(&n["origin"]);
        let dir = vec3(&n["direction"]);
        let hit = &n["hit"];
        if hit.is_object() {
            let p = vec3(&hit["point"]);
            if n["kind"] == "primary" {
                cross_at = Some(project(p));
            } else {
                add(origin, p);
            }
            for t in hit["terms"].as_array().unwrap() {
                for l in t["direct"]["lights"].as_array().into_iter().flatten() {
                    if l["shadow_ray"].is_object() {
                        let o = vec3(&l["shadow_ray"]["origin"]);
                        let dd = vec3(&l["shadow_ray"]["direction"]);
                        let len = l["distance"].as_f64().unwrap_or(1e3).min(1e3);
                        add(o, [0, 1, 2].map(|i| o[i] + dd[i] * len));
                        shadow_rays += 1;
                    }
                }
            }
        } else {
            add(origin, [0, 1, 2].map(|i| origin[i] + dir[i] * 1e3));
        }
    }
    let (cx, cy) = cross_at.expect("the primary ray hits");
    assert!(
        (cx - (x as f64 + 0.5)).abs() < 0.01 && (cy - (y as f64 + 0.5)).abs() < 0.01,
        "the test's camera is the scene's: the hit projects to the pixel centre, got ({cx}, {cy})"
    );
    assert!(shadow_rays > 0 && segments.len() >= 3, "{segments:?}");
    let distance = |(px, py): (f64, f64), ((ax, ay), (bx, by)): ((f64, f64), (f64, f64))| {
        let (dx, dy) = (bx - ax, by - ay);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((px - ax) * dx + (py - ay) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((px - ax - t * dx).powi(2) + (py - ay - t * dy).powi(2)).sqrt()
    };
    let before = image::open(d.join("before.png")).unwrap().to_rgb8();
    let after = image::open(d.join("after.png")).unwrap().to_rgb8();
    let colours = [
        [0xFF, 0xFF, 0xFF],
        [0xFF, 0xD0, 0x40],
        [0x40, 0xA0, 0xFF],
        [0x40, 0xFF, 0x60],
        [0x80, 0x20, 0x20],
    ];
    let mut changed = 0;
    for (px, py, p) in after.enumerate_pixels() {
        if p == before.get_pixel(px, py) {
            continue;
        }
        changed += 1;
        assert!(colours.contains(&p.0), "pixel ({px}, {py}) is {:?}", p.0);
        let centre = (px as f64 + 0.5, py as f64 + 0.5);
        let on_cross = (centre.0 - cx).abs() <= 5.0 && (centre.1 - cy).abs() <= 5.0;
        let on_ray = segments.iter().any(|&s| distance(centre, s) <= 1.5);
        assert!(
            on_cross || on_ray,
            "pixel ({px}, {py}) changed off every ray"
        );
    }
    // Along each projected segment (inside the image), the pixels show it.
    let (mut along, mut shown) = (0, 0);
    for &((ax, ay), (bx, by)) in &segments {
        for i in 0..=200 {
            let t = i as f64 / 200.0;
            let (px, py) = (ax + t * (bx - ax), ay + t * (by - ay));
            if px < 0.0 || py < 0.0 || px >= W as f64 || py >= H as f64 {
                continue;
            }
            along += 1;
            let near = (-1i64..=1).any(|oy| {
                (-1i64..=1).any(|ox| {
                    let (qx, qy) = (px as i64 + ox, py as i64 + oy);
                    qx >= 0
                        && qy >= 0
                        && (qx as u32) < W
                        && (qy as u32) < H
                        && after.get_pixel(qx as u32, qy as u32)
                            != before.get_pixel(qx as u32, qy as u32)
                })
            });
            shown += near as u32;
        }
    }
    assert!(changed > 50 && along > 100, "{changed} {along}");
    assert!(
        shown as f64 >= 0.95 * along as f64,
        "{shown} of {along} points along the rays drawn"
    );
}
