//! glTF `normalTexture` reaches the scene as a per-material normal map: its scale, a
//! linear (not sRGB-decoded) texture, and the uv set of the material.

use prism_scene::load;
use std::path::Path;

#[test]
fn damaged_helmet_normal_map_is_linear_and_carried() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes/DamagedHelmet/glTF/DamagedHelmet.gltf");
    let (scene, report) = load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        !report.warnings.iter().any(|w| w.contains("normal map")),
        "{:?}",
        report.warnings
    );
    assert_eq!(scene.normal_maps.len(), scene.materials.len());
    let map = scene.normal_maps[0].expect("the helmet's material has a normal map");
    assert_eq!(map.scale, 1.0);
    // A tangent-space normal map averages to about (0.5, 0.5, 1) when read linearly; an
    // sRGB decode would pull 0.5 down to about 0.21.
    let t = &scene.textures[map.texture as usize];
    let n = t.texels().len() as f64;
    let mean = |c: usize| t.texels().iter().map(|p| p[c] as f64).sum::<f64>() / n;
    assert!((mean(0) - 0.5).abs() < 0.08, "mean red {}", mean(0));
    assert!((mean(1) - 0.5).abs() < 0.08, "mean green {}", mean(1));
    assert!(mean(2) > 0.85, "mean blue {}", mean(2));
}
