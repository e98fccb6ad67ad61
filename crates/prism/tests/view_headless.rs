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
