//! The `prism` command's contract, end to end: it renders, writes decodable images and
//! statistics, is deterministic across thread counts, and refuses bad input with status 2,
//! a message naming the culprit and no output file.

use std::path::Path;
use std::process::{Command, Output};

/// Small images keep the suite fast.
const W: &str = "64";
const H: &str = "40";

fn prism(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_prism"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the prism binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn assert_success(o: &Output) {
    assert!(
        o.status.success(),
        "prism failed: {:?}\nstderr:\n{}",
        o.status,
        stderr(o)
    );
}

/// Every file in `dir`, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Reads a PFM into (width, height, floats row-major from the top).
fn read_pfm(path: &Path) -> (u32, u32, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    let mut fields = Vec::new();
    let mut start = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            fields.push(std::str::from_utf8(&bytes[start..i]).unwrap().to_owned());
            start = i + 1;
            if fields.len() == 3 {
                break;
            }
        }
    }
    assert_eq!(fields[0], "PF");
    let (w, h) = fields[1].split_once(' ').unwrap();
    let (w, h): (u32, u32) = (w.parse().unwrap(), h.parse().unwrap());
    assert_eq!(fields[2], "-1.0", "little-endian scale");
    let data: Vec<f32> = bytes[start..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(data.len(), (w * h * 3) as usize);
    let row = (w * 3) as usize;
    let top_down = data.chunks_exact(row).rev().flatten().copied().collect();
    (w, h, top_down)
}

fn read_exr(path: &Path) -> (u32, u32, Vec<f32>) {
    let img = image::open(path).unwrap().into_rgb32f();
    let (w, h) = img.dimensions();
    (w, h, img.into_raw())
}

#[test]
fn renders_the_builtin_scene_to_png_exr_and_pfm() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = prism(
        d,
        &[
            "render",
            "-o",
            "a.png",
            "--width",
            W,
            "--height",
            H,
            "--stats-json",
            "s.json",
        ],
    );
    assert_success(&o);
    let out = stdout(&o);
    for part in [
        "a.png",
        "64×40",
        "1 spp",
        "primary",
        "shadow",
        "reflection",
        "refraction",
    ] {
        assert!(out.contains(part), "{part} missing from stdout:\n{out}");
    }
    assert!(out.contains("Mrays/s") && out.contains("by weight") && out.contains("by depth"));
    // stderr is a pipe here: no progress bar, no escape codes.
    assert!(stderr(&o).is_empty(), "stderr: {:?}", stderr(&o));

    let png = image::open(d.join("a.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (64, 40));
    assert!(png.pixels().any(|p| p.0 != [0, 0, 0]), "the image is black");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("s.json")).unwrap()).unwrap();
    for key in [
        "width",
        "height",
        "spp",
        "render_seconds",
        "rays_total",
        "rays_by_kind",
        "mrays_per_second",
        "max_depth_reached",
        "rays_cut_by_weight",
        "rays_cut_by_depth",
        "threads",
        "scene",
        "output",
    ] {
        assert!(json.get(key).is_some(), "stats JSON lacks {key}: {json}");
    }
    let n = |v: &serde_json::Value| v.as_u64().unwrap();
    assert_eq!(
        (n(&json["width"]), n(&json["height"]), n(&json["spp"])),
        (64, 40, 1)
    );
    let kinds = &json["rays_by_kind"];
    let sum: u64 = ["primary", "shadow", "reflection", "refraction"]
        .iter()
        .map(|k| n(&kinds[*k]))
        .sum();
    assert_eq!(n(&json["rays_total"]), sum);
    assert_eq!(
        n(&kinds["primary"]),
        64 * 40,
        "one camera ray per pixel at 1 spp"
    );
    assert!(n(&kinds["shadow"]) > 0 && n(&kinds["reflection"]) > 0 && n(&kinds["refraction"]) > 0);
    let max_depth_reached = n(&json["max_depth_reached"]);
    assert!((1..=8).contains(&max_depth_reached), "{max_depth_reached}");
    let seconds = json["render_seconds"].as_f64().unwrap();
    assert!(seconds > 0.0 && seconds < 600.0);
    let mrays = json["mrays_per_second"].as_f64().unwrap();
    assert!((mrays - sum as f64 / seconds / 1e6).abs() <= 1e-6 * mrays.max(1.0));
    assert!(n(&json["threads"]) >= 1);
    assert_eq!(json["scene"], "<built-in>");
    assert_eq!(json["output"], "a.png");

    for name in ["b.exr", "c.PFM"] {
        assert_success(&prism(
            d,
            &["render", "-o", name, "--width", W, "--height", H],
        ));
    }
    let (ew, eh, exr) = read_exr(&d.join("b.exr"));
    let (pw, ph, pfm) = read_pfm(&d.join("c.PFM"));
    assert_eq!((ew, eh, pw, ph), (64, 40, 64, 40));
    assert!(exr.iter().all(|v| v.is_finite() && *v >= 0.0));
    assert_eq!(
        exr.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        pfm.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        "EXR and PFM hold the same linear pixels"
    );
    assert_eq!(
        files(d),
        ["a.png", "b.exr", "c.PFM", "s.json"],
        "no stray temporary files"
    );
}

#[test]
fn thread_count_does_not_change_the_image() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for threads in ["1", "2"] {
        for ext in ["exr", "pfm"] {
            let out = format!("t{threads}.{ext}");
            let args = [
                "render", "--width", W, "--height", H, "--spp", "4", "--seed", "3",
            ];
            assert_success(&prism(
                d,
                &[&args[..], &["--threads", threads, "-o", &out]].concat(),
            ));
        }
    }
    let bits = |v: Vec<f32>| v.into_iter().map(f32::to_bits).collect::<Vec<_>>();
    let exr1 = bits(read_exr(&d.join("t1.exr")).2);
    assert_eq!(
        exr1,
        bits(read_exr(&d.join("t2.exr")).2),
        "EXR differs between 1 and 2 threads"
    );
    let pfm1 = bits(read_pfm(&d.join("t1.pfm")).2);
    assert_eq!(
        pfm1,
        bits(read_pfm(&d.join("t2.pfm")).2),
        "PFM differs between 1 and 2 threads"
    );
    assert_eq!(exr1, pfm1);
}

#[test]
fn spp_above_one_jitters() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let common = ["render", "--width", "32", "--height", "20"];
    assert_success(&prism(d, &[&common[..], &["-o", "one.pfm"]].concat()));
    assert_success(&prism(
        d,
        &[&common[..], &["-o", "four.pfm", "--spp", "4"]].concat(),
    ));
    assert_ne!(
        read_pfm(&d.join("one.pfm")).2,
        read_pfm(&d.join("four.pfm")).2
    );
}

#[test]
fn exposure_brightens_png_only() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let common = ["render", "--width", "32", "--height", "20"];
    assert_success(&prism(d, &[&common[..], &["-o", "e0.png"]].concat()));
    assert_success(&prism(
        d,
        &[&common[..], &["-o", "e1.png", "--exposure", "1"]].concat(),
    ));
    assert_success(&prism(
        d,
        &[&common[..], &["-o", "e-1.png", "--exposure=-1"]].concat(),
    ));
    let sum = |name: &str| -> u64 {
        image::open(d.join(name))
            .unwrap()
            .to_rgb8()
            .into_raw()
            .iter()
            .map(|&b| b as u64)
            .sum()
    };
    assert!(sum("e1.png") > sum("e0.png") && sum("e0.png") > sum("e-1.png"));
    // Linear files ignore it, and say so.
    assert_success(&prism(d, &[&common[..], &["-o", "l0.pfm"]].concat()));
    let o = prism(
        d,
        &[&common[..], &["-o", "l1.pfm", "--exposure", "2"]].concat(),
    );
    assert_success(&o);
    assert!(
        stderr(&o).contains("--exposure applies to PNG only"),
        "{}",
        stderr(&o)
    );
    assert_eq!(read_pfm(&d.join("l0.pfm")).2, read_pfm(&d.join("l1.pfm")).2);
}

#[test]
fn renders_a_scene_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("s.toml"), VALID_SCENE).unwrap();
    let o = prism(
        d,
        &[
            "render",
            "s.toml",
            "-o",
            "s.png",
            "--width",
            "16",
            "--height",
            "10",
            "--stats-json",
            "st.json",
        ],
    );
    assert_success(&o);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("st.json")).unwrap()).unwrap();
    assert_eq!(json["scene"], "s.toml");
    assert!(image::open(d.join("s.png")).is_ok());
}

#[test]
fn no_subcommand_renders_the_default_scene_to_render_png() {
    // The full 800×512 default; the slowest test, but the contract is "prism" alone.
    let dir = tempfile::tempdir().unwrap();
    let o = prism(dir.path(), &[]);
    assert_success(&o);
    let png = image::open(dir.path().join("render.png")).unwrap();
    assert_eq!((png.width(), png.height()), (800, 512));
    assert!(stdout(&o).contains("render.png"));
}

#[test]
fn glass_shadows_transmit_lights_the_shadows_of_the_glass_balls() {
    // The built-in scene's two glass balls cast black shadows under Whitted's rule; with
    // `transmit` light reaches those floor pixels (and nothing else gets darker).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let common = ["render", "--width", W, "--height", H];
    assert_success(&prism(d, &[&common[..], &["-o", "block.pfm"]].concat()));
    assert_success(&prism(
        d,
        &[
            &common[..],
            &["-o", "transmit.pfm", "--glass-shadows", "transmit"],
        ]
        .concat(),
    ));
    let (block, transmit) = (
        read_pfm(&d.join("block.pfm")).2,
        read_pfm(&d.join("transmit.pfm")).2,
    );
    let brighter = block.iter().zip(&transmit).filter(|(b, t)| t > b).count();
    let darker = block.iter().zip(&transmit).filter(|(b, t)| t < b).count();
    assert!(brighter > 30, "{brighter} values brighter");
    assert_eq!(darker, 0);
    let o = prism(d, &[&common[..], &["--glass-shadows", "partly"]].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("block or transmit"), "{}", stderr(&o));
}

#[test]
fn help_mentions_every_option() {
    let dir = tempfile::tempdir().unwrap();
    let o = prism(dir.path(), &["render", "--help"]);
    assert_success(&o);
    let help = stdout(&o);
    for option in [
        "SCENE",
        "--output",
        "-o",
        "--width",
        "--height",
        "--spp",
        "--max-depth",
        "--threads",
        "--seed",
        "--exposure",
        "--glass-shadows",
        "--stats-json",
        "--help",
    ] {
        assert!(
            help.contains(option),
            "render --help lacks {option}:\n{help}"
        );
    }
    for explained in [
        "jitter",
        "box filter",
        "stops",
        "pixels",
        "render.png",
        "800",
        "512",
    ] {
        assert!(
            help.contains(explained),
            "render --help does not explain {explained}:\n{help}"
        );
    }
    let top = stdout(&prism(dir.path(), &["--help"]));
    assert!(top.contains("render"), "{top}");
    assert!(files(dir.path()).is_empty());
}

// ---------------------------------------------------------------------------------------
// Bad input: status 2, a message naming the culprit, no output file.
// ---------------------------------------------------------------------------------------

const VALID_SCENE: &str = r#"
background = [0.1, 0.1, 0.1]

[camera]
position = [0, 1, 5]
look_at = [0, 0.5, 0]
fov_y = 40

[materials.white]
type = "diffuse"
color = [0.8, 0.8, 0.8]

[[lights]]
type = "point"
position = [2, 4, 3]
intensity = 50

[[shapes]]
type = "sphere"
center = [0, 0.5, 0]
radius = 0.5
material = "white"

[[shapes]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "white"
"#;

/// Runs `args` in a fresh directory holding `scene` (if any) as `bad.toml`, expects status
/// 2, no file but the scene, and a message containing every one of `needles`.
fn assert_refused(scene: Option<&str>, args: &[&str], needles: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    if let Some(text) = scene {
        std::fs::write(d.join("bad.toml"), text).unwrap();
    }
    let mut all = vec!["render"];
    all.extend_from_slice(args);
    for (option, value) in [("--width", "16"), ("--height", "10"), ("-o", "out.png")] {
        if !args.contains(&option) {
            all.extend([option, value]);
        }
    }
    all.extend(["--stats-json", "s.json"]);
    let o = prism(d, &all);
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{all:?} should exit with 2; stderr:\n{err}"
    );
    assert!(err.starts_with("error: "), "{err}");
    for needle in needles {
        assert!(
            err.contains(needle),
            "{all:?}: message lacks {needle:?}:\n{err}"
        );
    }
    let expected: Vec<String> = scene.map(|_| "bad.toml".to_string()).into_iter().collect();
    assert_eq!(files(d), expected, "{all:?} left files behind");
    assert!(stdout(&o).is_empty());
    err
}

/// `VALID_SCENE` with `from` replaced by `to` (which must occur).
fn broken(from: &str, to: &str) -> String {
    assert!(VALID_SCENE.contains(from), "{from}");
    VALID_SCENE.replacen(from, to, 1)
}

/// The 1-based line of `VALID_SCENE` where `needle` first occurs.
fn line_of(needle: &str) -> String {
    let offset = VALID_SCENE.find(needle).unwrap();
    (VALID_SCENE[..offset].matches('\n').count() + 1).to_string()
}

#[test]
fn the_valid_scene_used_below_renders() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("ok.toml"), VALID_SCENE).unwrap();
    assert_success(&prism(
        dir.path(),
        &[
            "render", "ok.toml", "-o", "ok.png", "--width", "16", "--height", "10",
        ],
    ));
}

#[test]
fn refuses_impossible_resolutions() {
    assert_refused(None, &["--width", "0"], &["--width 0", "16384"]);
    assert_refused(None, &["--width", "20000"], &["--width 20000", "16384"]);
    assert_refused(None, &["--height", "0"], &["--height 0"]);
    assert_refused(None, &["--spp", "0"], &["--spp"]);
    assert_refused(None, &["--width", "-5"], &["--width"]);
}

#[test]
fn refuses_unknown_output_extensions() {
    assert_refused(
        None,
        &["-o", "out.jpg"],
        &["out.jpg", ".png", ".exr", ".pfm"],
    );
    assert_refused(None, &["-o", "out"], &["out", ".png"]);
    assert_refused(
        None,
        &["-o", "missing/out.png"],
        &["missing", "does not exist"],
    );
}

#[test]
fn refuses_a_missing_scene_file() {
    assert_refused(None, &["nope.toml"], &["nope.toml"]);
}

#[test]
fn refuses_a_toml_syntax_error() {
    let text = broken("fov_y = 40", "fov_y = = 40");
    assert_refused(
        Some(&text),
        &["bad.toml"],
        &["bad.toml", &format!(":{}", line_of("fov_y"))],
    );
}

#[test]
fn refuses_an_unknown_key() {
    let text = broken("radius = 0.5", "radius = 0.5\nradiuss = 1");
    let line = (line_of("radius = 0.5").parse::<usize>().unwrap() + 1).to_string();
    assert_refused(
        Some(&text),
        &["bad.toml"],
        &["bad.toml", &format!(":{line}"), "radiuss"],
    );
}

#[test]
fn refuses_an_unknown_material() {
    let text = broken("material = \"white\"", "material = \"chrome\"");
    let line = line_of("material = \"white\"");
    assert_refused(
        Some(&text),
        &["bad.toml"],
        &["bad.toml", &format!(":{line}"), "chrome"],
    );
}

#[test]
fn refuses_a_negative_radius() {
    let text = broken("radius = 0.5", "radius = -0.5");
    let line = line_of("radius = 0.5");
    assert_refused(
        Some(&text),
        &["bad.toml"],
        &["bad.toml", &format!(":{line}"), "radius"],
    );
}

#[test]
fn refuses_a_nan() {
    let text = broken("intensity = 50", "intensity = nan");
    let line = line_of("intensity = 50");
    assert_refused(
        Some(&text),
        &["bad.toml"],
        &["bad.toml", &format!(":{line}"), "nan"],
    );
}

#[test]
fn refuses_a_zero_length_direction() {
    let text = broken("normal = [0, 1, 0]", "normal = [0, 0, 0]");
    let line = line_of("normal = [0, 1, 0]");
    assert_refused(
        Some(&text),
        &["bad.toml"],
        &["bad.toml", &format!(":{line}"), "normal"],
    );
}

#[test]
fn refusal_keeps_an_existing_output_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("out.png"), b"precious").unwrap();
    let o = prism(
        d,
        &[
            "render",
            "nope.toml",
            "-o",
            "out.png",
            "--width",
            "16",
            "--height",
            "10",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read(d.join("out.png")).unwrap(), b"precious");
    assert_eq!(files(d), ["out.png"]);
}

#[test]
fn compare_measures_an_image_against_a_reference() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, spp) in [("a.exr", "1"), ("b.pfm", "1"), ("c.exr", "4")] {
        assert_success(&prism(
            d,
            &["--width", W, "--height", H, "--spp", spp, "-o", name],
        ));
    }
    // The same render in two formats compares perfectly.
    let same = prism(d, &["compare", "a.exr", "b.pfm", "--json"]);
    assert_success(&same);
    let json: serde_json::Value = serde_json::from_str(&stdout(&same)).unwrap();
    assert_eq!(json["mean_luminance_ratio"], 1.0);
    assert_eq!(json["block_error_mean"], 0.0);
    assert!(json["blocks"].as_u64().unwrap() > 0);
    // Anti-aliasing changes edges, so the block error is small but not zero.
    let aa = prism(d, &["compare", "c.exr", "a.exr", "--json"]);
    assert_success(&aa);
    let json: serde_json::Value = serde_json::from_str(&stdout(&aa)).unwrap();
    let e = json["block_error_mean"].as_f64().unwrap();
    assert!(e > 0.0 && e < 0.2, "{e}");
    // Different sizes and non-images are refused with status 2.
    assert_success(&prism(
        d,
        &["--width", "32", "--height", H, "-o", "small.exr"],
    ));
    let o = prism(d, &["compare", "small.exr", "a.exr"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("small.exr is 32×40"), "{}", stderr(&o));
    let o = prism(d, &["compare", "a.exr", "missing.exr"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("missing.exr"), "{}", stderr(&o));
}

/// `prism bench rays --group-cost` builds the wide BVH with chosen leaves
/// (`WideLeaves::Chosen`): another tree, the same answers (hits and Σt as without), the cost
/// echoed in the JSON; a cost that is not finite and above 0, or a BVH2 leaf size out of
/// range, is refused with status 2 and the parameter named.
#[test]
fn bench_rays_with_chosen_leaves_answers_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/showcase.toml");
    let made = prism(
        d,
        &[
            "bench",
            "rays",
            "--mesh",
            scene,
            "--subdivide",
            "1",
            "--write-tri",
            "m.tri",
            "--generate",
            "primary",
            "--out",
            "m.rays",
        ],
    );
    assert_success(&made);
    let run = |extra: &[&str]| {
        let mut args = vec![
            "bench", "rays", "--mesh", "m.tri", "--rays", "m.rays", "--json",
        ];
        args.extend_from_slice(extra);
        let o = prism(d, &args);
        assert_success(&o);
        serde_json::from_str::<serde_json::Value>(stdout(&o).trim()).unwrap()
    };
    let plain = run(&[]);
    let chosen = run(&["--group-cost", "0.7", "--bvh2-leaf", "2"]);
    assert_eq!(
        (&plain["hits"], &plain["sum_t"]),
        (&chosen["hits"], &chosen["sum_t"])
    );
    assert!(plain["hits"].as_u64().unwrap() > 0);
    assert_eq!(plain["group_cost"], serde_json::Value::Null);
    assert!((chosen["group_cost"].as_f64().unwrap() - 0.7).abs() < 1e-6);
    for (bad, needle) in [
        (&["--group-cost=0"][..], "group_cost"),
        (&["--group-cost", "inf"][..], "group_cost"),
        (
            &["--group-cost", "1", "--bvh2-leaf", "9"][..],
            "bvh2_leaf_size",
        ),
    ] {
        let mut args = vec!["bench", "rays", "--mesh", "m.tri", "--rays", "m.rays"];
        args.extend_from_slice(bad);
        let o = prism(d, &args);
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        assert!(stderr(&o).contains(needle), "{bad:?}: {}", stderr(&o));
    }
}
