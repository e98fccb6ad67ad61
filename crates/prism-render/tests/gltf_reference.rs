//! The reference scenes of `shared/refs` read from their glTF files (not the TOML
//! transcriptions) render like Blender Cycles, under the tolerances of
//! `shared/refs/README.md`.

use prism_core::{FrameBuffer, NoProgress, RenderSettings};
use prism_cpu::CpuCore;
use prism_math::Rgb;
use prism_render::compare::compare;
use prism_render::{RenderSystem, read_linear_image};
use std::path::{Path, PathBuf};

fn shared(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared")
        .join(rel)
}

fn render_gltf(name: &str) -> (Vec<Rgb>, Vec<Rgb>, usize, usize) {
    let (scene, report) =
        prism_scene::load(&shared(&format!("refs/{name}/{name}.gltf"))).expect("loads");
    assert!(
        !report.camera_generated && !report.default_light,
        "{report:?}"
    );
    assert_eq!(report.camera_used, Some(0));
    let reference = read_linear_image(&shared(&format!("refs/{name}/cycles.exr"))).unwrap();
    let (w, h) = (reference.width as usize, reference.height as usize);
    let mut system = RenderSystem::new(scene, Box::new(CpuCore::new())).expect("upload");
    let mut fb = FrameBuffer::new(w as u32, h as u32).unwrap();
    let settings = RenderSettings {
        spp: 16,
        jitter: true,
        ..RenderSettings::default()
    };
    system
        .render(&settings, &mut fb, &NoProgress)
        .expect("render");
    (fb.to_rgb(), reference.pixels, w, h)
}

#[test]
fn whitted_classic_gltf_matches_cycles() {
    let (image, reference, w, h) = render_gltf("whitted_classic");
    let c = compare(&image, &reference, w, h, 8);
    eprintln!("whitted_classic.gltf vs Cycles: {c:?}");
    assert!((c.mean_luminance_ratio - 1.0).abs() <= 0.005, "{c:?}");
    assert!(c.block_error_mean <= 0.015, "{c:?}");
    assert!(c.block_error_p95 <= 0.03, "{c:?}");
}

#[test]
fn diffuse_only_gltf_matches_cycles() {
    let (image, reference, w, h) = render_gltf("diffuse_only");
    let c = compare(&image, &reference, w, h, 8);
    eprintln!("diffuse_only.gltf vs Cycles: {c:?}");
    assert!((c.mean_luminance_ratio - 1.0).abs() <= 0.002, "{c:?}");
    assert!(c.block_error_mean <= 0.005, "{c:?}");
    assert!(c.block_error_p95 <= 0.015, "{c:?}");
}
