//! Prism against trusted renderers: the `whitted_classic` scene rendered by the CPU core,
//! compared with Blender Cycles' reference under the tolerances of `shared/refs/README.md`.

use prism_core::{FrameBuffer, NoProgress, RenderSettings};
use prism_cpu::CpuCore;
use prism_math::Rgb;
use prism_render::RenderSystem;
use prism_render::compare::compare;
use std::path::{Path, PathBuf};

fn shared(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared")
        .join(rel)
}

fn read_exr(path: &Path) -> (usize, usize, Vec<Rgb>) {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| {
            (
                res.width(),
                res.height(),
                vec![Rgb::BLACK; res.width() * res.height()],
            )
        },
        |(w, _, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = Rgb::new(r, g, b)
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    image.layer_data.channel_data.pixels
}

fn render(scene: prism_scene::Scene, width: u32, height: u32, spp: u32) -> Vec<Rgb> {
    let mut system = RenderSystem::new(scene, Box::new(CpuCore::new())).expect("upload");
    let mut fb = FrameBuffer::new(width, height).unwrap();
    let settings = RenderSettings {
        spp,
        jitter: spp > 1,
        ..RenderSettings::default()
    };
    system
        .render(&settings, &mut fb, &NoProgress)
        .expect("render");
    fb.to_rgb()
}

fn write_debug(name: &str, w: usize, h: usize, px: &[Rgb]) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let mut bytes = format!("PF\n{w} {h}\n-1.0\n").into_bytes();
    for y in (0..h).rev() {
        for c in &px[y * w..(y + 1) * w] {
            for v in c.to_array() {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    let _ = std::fs::write(dir.join(name), bytes);
}

#[test]
fn whitted_classic_matches_cycles() {
    let (w, h, reference) = read_exr(&shared("refs/whitted_classic/cycles.exr"));
    assert_eq!((w, h), (800, 512));
    let image = render(prism_scene::builtin_default(), 800, 512, 16);
    let c = compare(&image, &reference, w, h, 8);
    write_debug("whitted_classic.pfm", w, h, &image);
    eprintln!("whitted_classic vs Cycles: {c:?}");
    assert!((c.mean_luminance_ratio - 1.0).abs() <= 0.005, "{c:?}");
    assert!(c.block_error_mean <= 0.015, "{c:?}");
    assert!(c.block_error_p95 <= 0.03, "{c:?}");
}

#[test]
fn diffuse_only_matches_cycles() {
    let (w, h, reference) = read_exr(&shared("refs/diffuse_only/cycles.exr"));
    assert_eq!((w, h), (800, 512));
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/diffuse-only.toml");
    let (scene, report) = prism_scene::load(&path).expect("scenes/diffuse-only.toml loads");
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    let image = render(scene, 800, 512, 16);
    let c = compare(&image, &reference, w, h, 8);
    write_debug("diffuse_only.pfm", w, h, &image);
    eprintln!("diffuse_only vs Cycles: {c:?}");
    assert!((c.mean_luminance_ratio - 1.0).abs() <= 0.002, "{c:?}");
    assert!(c.block_error_mean <= 0.005, "{c:?}");
    assert!(c.block_error_p95 <= 0.015, "{c:?}");
}
