//! glTF `metallicRoughnessTexture` and `emissiveTexture` reach the scene per texel: the
//! metallic-roughness texture (linear) as a partial specular's map with the factors and its
//! KHR_texture_transform, the emissive texture (sRGB-decoded) beside the material's emission
//! factor × strength; neither is reduced to its mean any more.

use prism_core::{Material, UvTransform};
use prism_scene::load;
use std::path::Path;

/// Writes a one-quad glTF into `dir` with three primitives: material 0 metallic through a
/// 2×1 metallic-roughness texture (a metal texel, a rough dielectric texel; offset by a
/// KHR_texture_transform), material 1 whose texture has no metal at all, material 2 glowing
/// through a 2×1 emissive texture.
fn write_model(dir: &Path) -> std::path::PathBuf {
    let png = |name: &str, texels: [[u8; 3]; 2]| {
        image::RgbImage::from_raw(2, 1, texels.concat())
            .unwrap()
            .save(dir.join(name))
            .unwrap();
    };
    png("mr.png", [[0, 0, 255], [0, 255, 0]]);
    png("dull.png", [[0, 40, 0], [0, 200, 0]]);
    png("glow.png", [[255, 255, 255], [128, 0, 0]]);
    let mut bin = Vec::new();
    for p in [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ] {
        p.iter().for_each(|v| bin.extend(v.to_le_bytes()));
    }
    for uv in [[0.0f32, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]] {
        uv.iter().for_each(|v| bin.extend(v.to_le_bytes()));
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend(i.to_le_bytes());
    }
    std::fs::write(dir.join("quad.bin"), &bin).unwrap();
    let primitive = |m: u32| {
        format!(
            r#"{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 2, "material": {m}}}"#
        )
    };
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "extensionsUsed": ["KHR_texture_transform", "KHR_materials_emissive_strength"],
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [{}, {}, {}]}}],
  "buffers": [{{"uri": "quad.bin", "byteLength": {}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 32}},
    {{"buffer": 0, "byteOffset": 80, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
      "min": [0, 0, 0], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}},
    {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ],
  "images": [{{"uri": "mr.png"}}, {{"uri": "dull.png"}}, {{"uri": "glow.png"}}],
  "textures": [{{"source": 0}}, {{"source": 1}}, {{"source": 2}}],
  "materials": [
    {{"name": "metal", "pbrMetallicRoughness": {{
      "baseColorFactor": [0.8, 0.7, 0.6, 1],
      "metallicFactor": 1, "roughnessFactor": 0.5,
      "metallicRoughnessTexture": {{"index": 0,
        "extensions": {{"KHR_texture_transform": {{"offset": [0.25, 0]}}}}}}}}}},
    {{"name": "dull", "pbrMetallicRoughness": {{
      "metallicFactor": 1, "metallicRoughnessTexture": {{"index": 1}}}}}},
    {{"name": "glow", "pbrMetallicRoughness": {{"metallicFactor": 0}},
      "emissiveFactor": [1, 0.5, 0.25], "emissiveTexture": {{"index": 2}},
      "extensions": {{"KHR_materials_emissive_strength": {{"emissiveStrength": 4}}}}}}
  ]
}}"#,
        primitive(0),
        primitive(1),
        primitive(2),
        bin.len()
    );
    let path = dir.join("pbr.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn metallic_roughness_and_emissive_textures_are_kept_per_texel() {
    let dir = tempfile::tempdir().unwrap();
    let (scene, report) = load(&write_model(dir.path())).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        !report.warnings.iter().any(|w| w.contains("mean")),
        "{:?}",
        report.warnings
    );
    let Material::PartialSpecular {
        specularity,
        roughness,
        metallic_roughness: Some(map),
        ..
    } = scene.materials[0]
    else {
        panic!("{:?}", scene.materials[0]);
    };
    assert_eq!((map.metallic, map.roughness), (1.0, 0.5));
    assert_eq!(
        map.uv_transform,
        UvTransform::from_offset_rotation_scale([0.25, 0.0], 0.0, [1.0, 1.0])
    );
    // Read linearly: blue is metallic, green roughness, exactly as stored.
    let t = &scene.textures[map.texture as usize];
    assert_eq!(t.texels(), &[[0.0, 0.0, 1.0, 1.0], [0.0, 1.0, 0.0, 1.0]]);
    // The material as a whole keeps its mean (m = 0.5, r = 0.5 · 0.5) for reports.
    assert_eq!(roughness, 0.25);
    assert!(
        (specularity - 0.5 * 0.75 * 0.75).abs() < 1e-6,
        "{specularity}"
    );
    // Metallic 0 in every texel: diffuse, no map.
    assert!(
        matches!(scene.materials[1], Material::Diffuse { .. }),
        "{:?}",
        scene.materials[1]
    );
    // Emission: the factor times the strength, the texture beside it, sRGB-decoded.
    assert_eq!(scene.emission[2], prism_core::Rgb::new(4.0, 2.0, 1.0));
    assert_eq!(scene.emissive_textures.len(), scene.materials.len());
    assert!(scene.emissive_textures[0].is_none());
    let glow = scene.emissive_textures[2].expect("material 2 glows through its texture");
    let g = scene.textures[glow.texture as usize].texels();
    assert_eq!(g[0], [1.0; 4]);
    // sRGB 128 is linear 0.2158.
    assert!(
        (g[1][0] - 0.2158).abs() < 1e-3 && g[1][1] == 0.0,
        "{:?}",
        g[1]
    );
}

#[test]
fn damaged_helmet_keeps_its_metallic_roughness_and_emissive_textures() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes/DamagedHelmet/glTF/DamagedHelmet.gltf");
    let (scene, report) = load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        !report.warnings.iter().any(|w| w.contains("mean")),
        "{:?}",
        report.warnings
    );
    let Material::PartialSpecular {
        metallic_roughness: Some(map),
        ..
    } = scene.materials[0]
    else {
        panic!("{:?}", scene.materials[0]);
    };
    let glow = scene.emissive_textures[0].expect("the helmet glows through a texture");
    assert_ne!(map.texture, glow.texture);
    // The visor's emissive texture is mostly black: its mean is far below its brightest texel.
    let texels = scene.textures[glow.texture as usize].texels();
    let max = texels.iter().map(|t| t[1]).fold(0.0f32, f32::max);
    let mean = texels.iter().map(|t| t[1] as f64).sum::<f64>() / texels.len() as f64;
    assert!(max > 0.5 && mean < 0.2 * max as f64, "{max} {mean}");
}

#[test]
fn included_twice_each_copy_keeps_its_own_textures() {
    let dir = tempfile::tempdir().unwrap();
    write_model(dir.path());
    let toml = "[camera]\nposition = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov_y = 40\n\n\
                [[lights]]\ntype = \"point\"\nposition = [0, 2, 2]\nintensity = 10\n\n\
                [[include]]\nfile = \"pbr.gltf\"\n\n\
                [[include]]\nfile = \"pbr.gltf\"\ntransform = { translate = [2, 0, 0] }\n";
    let path = dir.path().join("twice.toml");
    std::fs::write(&path, toml).unwrap();
    let (scene, _) = load(&path).unwrap_or_else(|e| panic!("{e}"));
    let per_file = scene.materials.len() / 2;
    let map_texture = |m: usize| match scene.materials[m] {
        Material::PartialSpecular {
            metallic_roughness: Some(map),
            ..
        } => map.texture,
        other => panic!("{other:?}"),
    };
    let glow = |m: usize| scene.emissive_textures[m].expect("it glows").texture;
    let textures_per_file = scene.textures.len() as u32 / 2;
    assert!(textures_per_file >= 2);
    assert_eq!(map_texture(per_file), map_texture(0) + textures_per_file);
    assert_eq!(glow(per_file + 2), glow(2) + textures_per_file);
    assert_eq!(scene.emission[per_file + 2], scene.emission[2]);
}
