//! The Whitted integrator traced breadth first (the CPU core's wavefront) gives every pixel of
//! the recursive trace bit for bit, and the same statistics, on the default scene, the scene
//! files of `scenes/` and glTF models from `shared/scenes/` (glass, textures, emission).

use prism_core::{FrameBuffer, NoProgress, RenderCore, RenderSettings};
use prism_cpu::CpuCore;
use prism_render::RenderSystem;
use prism_scene::Scene;
use std::path::Path;

/// A core holding `scene`, tracing breadth first or not.
fn core(scene: &Scene, wavefront: bool) -> CpuCore {
    let mut core = CpuCore::new();
    RenderSystem::upload_scene(scene, &mut core).expect("the scene uploads");
    core.set_wavefront(wavefront);
    core
}

/// Renders `scene` at 96×64 with `spp` samples on `threads` threads both ways and compares
/// the pixels' bits and the statistics; returns whether the wavefront was taken.
fn assert_same(name: &str, scene: &Scene, spp: u32, threads: usize) -> bool {
    let settings = RenderSettings {
        spp,
        jitter: spp > 1,
        threads,
        ..RenderSettings::default()
    };
    let render = |wavefront: bool| {
        let mut core = core(scene, wavefront);
        let mut fb = FrameBuffer::new(96, 64).unwrap();
        core.render(&settings, &mut fb, &NoProgress).unwrap();
        let taken = core.traces_breadth_first(&settings).unwrap();
        let bits: Vec<[u32; 3]> = fb
            .to_rgb()
            .iter()
            .map(|c| c.to_array().map(f32::to_bits))
            .collect();
        let s = core.stats();
        let stats = (
            s.rays,
            s.max_depth_reached,
            s.rays_cut_by_weight,
            s.rays_cut_by_depth,
        );
        (bits, stats, taken)
    };
    let (wave, wave_stats, taken) = render(true);
    let (recursive, recursive_stats, recursive_taken) = render(false);
    assert!(
        !recursive_taken,
        "{name}: the switch turns the wavefront off"
    );
    let differing = wave.iter().zip(&recursive).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "{name}: {differing} pixels differ");
    assert_eq!(wave_stats, recursive_stats, "{name}: statistics");
    assert!(wave_stats.0.primary > 0, "{name}");
    taken
}

fn load(relative: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(relative);
    prism_scene::load(&path)
        .unwrap_or_else(|e| panic!("{relative} does not load: {e}"))
        .0
}

#[test]
fn default_scene_is_the_recursions_bit_for_bit_on_any_thread_count() {
    let scene = prism_scene::builtin_default();
    for (spp, threads) in [(1, 1), (1, 2), (3, 2)] {
        assert!(assert_same("default", &scene, spp, threads));
    }
}

#[test]
fn scene_files_are_the_recursions_bit_for_bit() {
    // Partial specular checker tiles, spot and directional lights, absorbing glass (showcase);
    // mirror and glass in a closed box (cornell-box); area lights seen as points
    // (area-lights); diffuse only.
    for name in [
        "showcase",
        "cornell-box",
        "area-lights",
        "diffuse-only",
        "whitted-classic",
    ] {
        let scene = load(&format!("../../scenes/{name}.toml"));
        assert!(
            assert_same(name, &scene, 2, 2),
            "{name} takes the wavefront"
        );
    }
}

#[test]
fn gltf_models_are_the_recursions_bit_for_bit() {
    // Glass (KHR_materials_transmission), textures with metallic-roughness maps and emission,
    // an emissive ceiling lighting a box (point emitters).
    let shared = "../../../shared/scenes";
    for (file, wavefront) in [
        (
            "GlassHurricaneCandleHolder/glTF-Binary/GlassHurricaneCandleHolder.glb",
            true,
        ),
        ("WaterBottle/glTF/WaterBottle.gltf", true),
        ("CornellBox-bevy/CornellBox.glb", true),
        // BLEND coverage: traced by the recursion throughout.
        ("AlphaBlendModeTest/glTF/AlphaBlendModeTest.gltf", false),
    ] {
        let scene = load(&format!("{shared}/{file}"));
        assert_eq!(assert_same(file, &scene, 1, 2), wavefront, "{file}");
    }
}
