//! End to end under Xvfb: start a virtual X server, run `prism view` in a real window driven
//! by a script (camera moves) and xdotool (keys that end its pauses; a Ctrl+click that prints
//! the pixel's explanation and a click that focuses the lens), grab the window with
//! ImageMagick's `import`, and check that the picture changed when the camera moved and that
//! each grab equals `prism render` of the same camera and samples.
//!
//! Tolerance: at most 1 code value per channel (the viewer encodes sRGB exactly as the PNG
//! writer does, and a 24-bit X visual keeps the bytes, so the grabs are expected to be equal).
//! Skips, saying so, only when Xvfb is not installed; `.ci/run` installs it. Screenshots are
//! left in `target/tmp/view_xvfb/` for a person to look at.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn installed(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn run(dir: &Path, program: &str, args: &[&str], display: &str) {
    let out = Command::new(program)
        .current_dir(dir)
        .env("DISPLAY", display)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{program}: {e}"));
    assert!(
        out.status.success(),
        "{program} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn png(path: &Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

/// Largest per-channel difference and mean absolute difference.
fn diff(a: &image::RgbImage, b: &image::RgbImage) -> (u8, f64) {
    assert_eq!(a.dimensions(), b.dimensions());
    let mut max = 0u8;
    let mut sum = 0u64;
    for (p, q) in a.as_raw().iter().zip(b.as_raw()) {
        let d = p.abs_diff(*q);
        max = max.max(d);
        sum += d as u64;
    }
    (max, sum as f64 / a.as_raw().len() as f64)
}

#[test]
fn viewer_window_under_xvfb_moves_and_matches_prism_render() {
    for tool in ["Xvfb", "xdotool", "import"] {
        if !installed(tool) {
            println!(
                "skipping the Xvfb test: {tool} is not installed (apt-get install xvfb xdotool imagemagick)"
            );
            return;
        }
    }
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("view_xvfb");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();

    // A free display number, from Xvfb itself.
    let mut xvfb = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "640x480x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut number = String::new();
    let mut out = xvfb.stdout.take().unwrap();
    let mut byte = [0u8; 1];
    while out.read(&mut byte).unwrap_or(0) == 1 && byte[0] != b'\n' {
        number.push(byte[0] as char);
    }
    let _xvfb = Killed(xvfb);
    let display = format!(":{}", number.trim());
    assert!(number.trim().parse::<u32>().is_ok(), "Xvfb gave no display");

    let script = "# four samples at the scene camera, held for the screenshot\n\
                  3 pause 60\n\
                  4 look-at 1.5 2.2 6.0 0.3 0.8 0.0\n\
                  7 pause 60\n";
    std::fs::write(dir.join("s.txt"), script).unwrap();
    let size = ["--width", "160", "--height", "100"];
    let mut viewer = Command::new(env!("CARGO_BIN_EXE_prism"))
        .current_dir(&dir)
        .env("DISPLAY", &display)
        .args(["view", "--script", "s.txt", "--frames", "8", "--no-overlay"])
        .args(size)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = viewer.stdout.take().unwrap();
    let mut stderr = viewer.stderr.take().unwrap();
    let viewer = Killed(viewer);
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut wait_for = |prefix: &str| -> String {
        loop {
            match rx.recv_timeout(Duration::from_secs(120)) {
                Ok(line) if line.starts_with(prefix) => return line,
                Ok(_) => {}
                Err(_) => {
                    let mut err = String::new();
                    let _ = stderr.read_to_string(&mut err);
                    panic!("the viewer never printed `{prefix}`; stderr:\n{err}");
                }
            }
        }
    };
    let id = wait_for("window id ")
        .trim_start_matches("window id ")
        .to_string();
    // Xvfb has no window manager: focus the window before sending it keys or clicks.
    let xdotool = |args: &[&str]| {
        let mut all = vec!["windowfocus", "--sync", id.as_str()];
        all.extend(args);
        run(&dir, "xdotool", &all, &display);
    };
    let mut grab = |name: &str| {
        wait_for("paused at frame");
        run(&dir, "import", &["-window", &id, name], &display);
    };
    grab("grab-home.png");
    xdotool(&["key", "space"]);
    grab("grab-moved.png");
    // Real clicks on the paused window: Ctrl+click prints the pixel's explanation, a plain
    // click focuses the lens on the floor under the cursor.
    xdotool(&[
        "mousemove",
        "--window",
        &id,
        "80",
        "50",
        "keydown",
        "ctrl",
        "click",
        "1",
        "keyup",
        "ctrl",
    ]);
    let header = wait_for("pixel (");
    assert!(
        header.starts_with("pixel (80, 50) of <built-in> from the viewer's camera at 160×100"),
        "{header}"
    );
    xdotool(&["mousemove", "--window", &id, "80", "95", "click", "1"]);
    let focus = wait_for("focus ");
    assert!(focus.ends_with("(pixel 80,95)"), "{focus}");
    xdotool(&["key", "space"]);
    let _ = wait_for("8 frames at 160");
    drop(viewer);

    // The same cameras through `prism render`.
    let text = include_str!("../../../scenes/whitted-classic.toml");
    let start = text.find("[camera]").unwrap();
    let end = start + text[start..].find("fov_y").unwrap();
    let moved = format!(
        "{}[camera]\nposition = [1.5, 2.2, 6.0]\nlook_at = [0.3, 0.8, 0.0]\nup = [0, 1, 0]\n{}",
        &text[..start],
        &text[end..]
    );
    std::fs::write(dir.join("moved.toml"), moved).unwrap();
    let prism = env!("CARGO_BIN_EXE_prism");
    let mut args = vec!["render", "--spp", "4", "-o", "render-home.png"];
    args.extend(size);
    run(&dir, prism, &args, &display);
    let mut args = vec![
        "render",
        "moved.toml",
        "--spp",
        "4",
        "-o",
        "render-moved.png",
    ];
    args.extend(size);
    run(&dir, prism, &args, &display);

    let (home, moved) = (
        png(&dir.join("grab-home.png")),
        png(&dir.join("grab-moved.png")),
    );
    assert_eq!(home.dimensions(), (160, 100), "the grab is the window");
    let (_, change) = diff(&home, &moved);
    assert!(
        change > 5.0,
        "the picture must change when the camera moves (mean diff {change})"
    );
    for (grab, render) in [(&home, "render-home.png"), (&moved, "render-moved.png")] {
        let (max, mean) = diff(grab, &png(&dir.join(render)));
        assert!(
            max <= 1,
            "window vs {render}: max diff {max}, mean {mean} (see {})",
            dir.display()
        );
    }
}
