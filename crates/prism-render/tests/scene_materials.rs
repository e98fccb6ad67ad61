//! Real models rendered the way their authors meant: thin-walled glTF transmission, alphaMode
//! BLEND, and Cornell boxes lit by their emissive ceilings (models from `shared/scenes/`).

use prism_core::{FrameBuffer, IntegratorKind, Material, NoProgress, RenderSettings, Rgb};
use prism_cpu::CpuCore;
use prism_render::RenderSystem;
use prism_scene::Scene;
use std::path::{Path, PathBuf};

fn shared(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes")
        .join(rel)
}

fn render(scene: Scene, integrator: IntegratorKind, w: u32, h: u32) -> Vec<Rgb> {
    let mut system = RenderSystem::new(scene, Box::new(CpuCore::new())).unwrap();
    let mut fb = FrameBuffer::new(w, h).unwrap();
    let settings = RenderSettings {
        integrator,
        ..RenderSettings::default()
    };
    system.render(&settings, &mut fb, &NoProgress).unwrap();
    fb.to_rgb()
}

fn mean_luminance(px: &[Rgb]) -> f32 {
    px.iter().map(|c| c.luminance()).sum::<f32>() / px.len() as f32
}

#[test]
fn a_cornell_box_is_lit_by_its_ceiling_in_whitted_and_gets_no_default_light() {
    let (scene, report) =
        prism_scene::load(&shared("CornellBox-McGuire/CornellBox-Original.obj")).unwrap();
    assert!(!report.default_light, "{:?}", report.warnings);
    assert!(scene.lights.is_empty());
    assert!(scene.emission.iter().any(|e| !e.is_black()));
    let lit = render(scene.clone(), IntegratorKind::Whitted, 40, 40);
    assert!(lit.iter().all(|c| c.is_finite()));
    // Without its emission nothing lights it: every bit of light came from the ceiling.
    let mut dark = scene;
    dark.emission.clear();
    let unlit = render(dark, IntegratorKind::Whitted, 40, 40);
    assert!(unlit.iter().all(|c| c.is_black()));
    let mean = mean_luminance(&lit);
    assert!(mean > 0.02, "mean luminance {mean}");
    // The lower half of the framed box (floor, the boxes' tops) is lit.
    let lower = mean_luminance(&lit[20 * 40..32 * 40]);
    assert!(lower > 0.01, "lower half {lower}");
}

#[test]
fn thin_walled_gltf_transmission_is_a_thin_dielectric_tinted_by_the_base_colour() {
    let (scene, _) = prism_scene::load(&shared("TransmissionTest/TransmissionTest.glb")).unwrap();
    let thin: Vec<Rgb> = scene
        .materials
        .iter()
        .filter_map(|m| match m {
            Material::ThinDielectric { tint, .. } => Some(*tint),
            _ => None,
        })
        .collect();
    assert!(thin.len() >= 4, "{:?}", scene.materials);
    // "YellowTrans": base colour (0.847, 0.871, 0.093).
    assert!(
        thin.iter()
            .any(|t| (t.r - 0.846_873_8).abs() < 1e-5 && (t.b - 0.093_059_03).abs() < 1e-5),
        "{thin:?}"
    );
    // Volumes stay solid glass.
    let (solid, _) = prism_scene::load(&shared(
        "TransmissionRoughnessTest/glTF-Binary/TransmissionRoughnessTest.glb",
    ))
    .unwrap();
    assert!(
        solid
            .materials
            .iter()
            .all(|m| !matches!(m, Material::ThinDielectric { .. }))
    );
    assert!(
        solid
            .materials
            .iter()
            .any(|m| matches!(m, Material::Dielectric { .. }))
    );
}

#[test]
fn alpha_mode_blend_becomes_partial_coverage() {
    let (scene, report) =
        prism_scene::load(&shared("AlphaBlendModeTest/glTF/AlphaBlendModeTest.gltf")).unwrap();
    let blend = scene
        .material_names
        .iter()
        .position(|n| n == "MatBlend")
        .expect("MatBlend");
    assert_eq!(scene.blend.len(), scene.materials.len());
    assert_eq!(scene.blend[blend], Some(1.0));
    assert_eq!(scene.blend.iter().filter(|b| b.is_some()).count(), 1);
    assert!(!report.warnings.iter().any(|w| w.contains("BLEND")));
    // GlassVaseFlowers' "GlassAlpha": base colour alpha 0.3.
    let (vase, _) =
        prism_scene::load(&shared("GlassVaseFlowers/glTF-Binary/GlassVaseFlowers.glb")).unwrap();
    let glass = vase
        .material_names
        .iter()
        .position(|n| n == "GlassAlpha")
        .expect("GlassAlpha");
    assert!((vase.blend[glass].unwrap() - 0.3).abs() < 1e-6);
    // Rendered: the blended plane lets the backdrop through, so it differs from opaque.
    let mut opaque = scene.clone();
    opaque.blend.clear();
    let a = render(scene, IntegratorKind::Whitted, 48, 24);
    let b = render(opaque, IntegratorKind::Whitted, 48, 24);
    assert!(a.iter().all(|c| c.is_finite()));
    assert_ne!(a, b);
}

#[test]
fn gltf_tangents_are_read_and_agree_with_the_derived_ones() {
    let (scene, _) = prism_scene::load(&shared("WaterBottle/glTF/WaterBottle.gltf")).unwrap();
    let mesh = scene
        .meshes
        .iter()
        .find(|m| m.tangents.is_some())
        .expect("WaterBottle has TANGENT");
    let (tangents, uvs) = (mesh.tangents.as_ref().unwrap(), mesh.uvs.as_ref().unwrap());
    assert_eq!(tangents.len(), mesh.positions.len());
    // Where the uv mapping is regular, the file's tangent points along the triangle's ∂p/∂u
    // and has its handedness: the file's and Prism's conventions agree.
    let (mut agree, mut compared) = (0, 0);
    for t in &mesh.triangles {
        let p = t.map(|i| mesh.positions[i as usize]);
        let derived = prism_cpu::normal_map::triangle_tangent(p, t.map(|i| uvs[i as usize]));
        if derived == prism_math::Vec4::ZERO {
            continue;
        }
        let given = tangents[t[0] as usize];
        compared += 1;
        if given.truncate().dot(derived.truncate()) > 0.7 && given.w == derived.w {
            agree += 1;
        }
    }
    assert!(compared > 1000, "{compared}");
    assert!(agree * 10 > compared * 9, "{agree} of {compared}");
    // They reach the core: a render with them differs from one with derived tangents.
    let mut derived = scene.clone();
    for m in &mut derived.meshes {
        m.tangents = None;
    }
    let a = render(scene, IntegratorKind::Whitted, 32, 32);
    let b = render(derived, IntegratorKind::Whitted, 32, 32);
    assert_ne!(a, b);
}
