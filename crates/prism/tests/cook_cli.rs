//! `prism render --integrator cook` end to end: it reduces to `whitted` on the built-in scene,
//! honours the lens, filter, sequence and time-limit options, renders the Cook showcase scene,
//! and refuses bad values with status 2.

use std::path::Path;
use std::process::{Command, Output};

fn prism(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_prism"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the prism binary runs")
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "prism failed: {:?}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const SIZE: [&str; 4] = ["--width", "64", "--height", "40"];

#[test]
fn cook_at_the_pixel_centre_is_the_whitted_image_byte_for_byte() {
    let dir = scratch("cook-reduction");
    ok(&prism(&dir, &[&SIZE[..], &["-o", "w.exr"]].concat()));
    ok(&prism(
        &dir,
        &[&SIZE[..], &["--integrator", "cook", "-o", "c.exr"]].concat(),
    ));
    assert_eq!(
        std::fs::read(dir.join("w.exr")).unwrap(),
        std::fs::read(dir.join("c.exr")).unwrap()
    );
}

#[test]
fn lens_filter_and_sequence_change_the_image_and_stay_deterministic() {
    let dir = scratch("cook-options");
    let render = |out: &str, extra: &[&str]| {
        let args = [
            &SIZE[..],
            &["--integrator", "cook", "--spp", "4", "-o", out],
            extra,
        ]
        .concat();
        ok(&prism(&dir, &args));
        std::fs::read(dir.join(out)).unwrap()
    };
    let plain = render("plain.exr", &[]);
    let lens = render("lens.exr", &["--aperture", "0.2", "--focus", "5"]);
    let f_number = render("f.exr", &["--f-number", "0.05", "--focus", "5"]);
    let tent = render("tent.exr", &["--filter", "tent:1.5"]);
    let random = render("random.exr", &["--sequence", "independent"]);
    for other in [&lens, &f_number, &tent, &random] {
        assert_ne!(&plain, other);
    }
    let again = render(
        "lens2.exr",
        &["--aperture", "0.2", "--focus", "5", "--threads", "1"],
    );
    assert_eq!(lens, again, "deterministic for any thread count");
}

#[test]
fn time_limit_stops_after_a_whole_pass() {
    let dir = scratch("cook-time-limit");
    let o = prism(
        &dir,
        &[
            &SIZE[..],
            &[
                "--integrator",
                "cook",
                "--spp",
                "65536",
                "--time-limit",
                "0.05",
                "--stats-json",
                "s.json",
                "-o",
                "t.exr",
            ],
        ]
        .concat(),
    );
    ok(&o);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("time limit: stopped after"), "{stderr}");
    let stats = std::fs::read_to_string(dir.join("s.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&stats).unwrap();
    let spp = v["spp"].as_u64().unwrap();
    assert!((1..65536).contains(&spp), "{spp} samples per pixel");
}

#[test]
fn the_cook_showcase_renders() {
    let dir = scratch("cook-showcase");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/cook-showcase.toml");
    let o = prism(
        &dir,
        &[
            scene.to_str().unwrap(),
            "--integrator",
            "cook",
            "--spp",
            "2",
            "--width",
            "48",
            "--height",
            "30",
            "-o",
            "s.png",
        ],
    );
    ok(&o);
    assert!(dir.join("s.png").is_file());
}

#[test]
fn bad_cook_options_are_refused() {
    let dir = scratch("cook-bad");
    for (args, needle) in [
        (vec!["--filter", "lanczos"], "unknown filter `lanczos`"),
        (vec!["--filter", "tent:-1"], "radius -1 is outside"),
        (vec!["--aperture", "-0.1"], "--aperture -0.1"),
        (
            vec!["--aperture", "0.1", "--f-number", "2"],
            "cannot be used with",
        ),
        (vec!["--focus", "0"], "--focus 0"),
        (vec!["--time-limit", "nan"], "--time-limit NaN"),
        (vec!["--sequence", "halton"], "unknown sequence `halton`"),
    ] {
        let o = prism(&dir, &[&SIZE[..], &["-o", "x.png"], &args[..]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!dir.join("x.png").exists());
    }
}
