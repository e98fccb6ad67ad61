//! glTF animations sampled over the shutter: a tiny in-test file whose mesh node translates
//! (LINEAR) and turns (STEP) and whose camera slides (CUBICSPLINE).

use prism_core::{Motion, MotionTarget};
use prism_math::{Quat, Vec3};
use prism_scene::{LoadOptions, Scene, load_with};
use std::path::{Path, PathBuf};

/// Little-endian bytes of `values`.
fn bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Writes `anim.gltf` + `anim.bin` into `dir`.
fn write_file(dir: &Path) -> PathBuf {
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let parts: [Vec<f32>; 5] = [
        vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        vec![0.0, 1.0],
        vec![0.0, 0.0, 0.0, 2.0, 0.0, 0.0],
        vec![0.0, 0.0, 0.0, 1.0, 0.0, s, 0.0, s],
        // in-tangent, value, out-tangent per key (zero tangents: smoothstep).
        vec![
            0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 5.0, 0.0, 0.0,
            0.0,
        ],
    ];
    let mut bin = Vec::new();
    let mut views = Vec::new();
    for p in &parts {
        views.push(format!(
            r#"{{"buffer": 0, "byteOffset": {}, "byteLength": {}}}"#,
            bin.len(),
            4 * p.len()
        ));
        bin.extend(bytes(p));
    }
    std::fs::write(dir.join("anim.bin"), &bin).unwrap();
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "buffers": [{{"uri": "anim.bin", "byteLength": {}}}],
  "bufferViews": [{}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
      "min": [0, 0, 0], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]}},
    {{"bufferView": 2, "componentType": 5126, "count": 2, "type": "VEC3"}},
    {{"bufferView": 3, "componentType": 5126, "count": 2, "type": "VEC4"}},
    {{"bufferView": 4, "componentType": 5126, "count": 6, "type": "VEC3"}}
  ],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}}}]}}],
  "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.8, "znear": 0.1}}}}],
  "nodes": [
    {{"mesh": 0}},
    {{"camera": 0, "translation": [0, 0, 5]}}
  ],
  "scenes": [{{"nodes": [0, 1]}}],
  "scene": 0,
  "animations": [{{
    "samplers": [
      {{"input": 1, "output": 2, "interpolation": "LINEAR"}},
      {{"input": 1, "output": 3, "interpolation": "STEP"}},
      {{"input": 1, "output": 4, "interpolation": "CUBICSPLINE"}}
    ],
    "channels": [
      {{"sampler": 0, "target": {{"node": 0, "path": "translation"}}}},
      {{"sampler": 1, "target": {{"node": 0, "path": "rotation"}}}},
      {{"sampler": 2, "target": {{"node": 1, "path": "translation"}}}}
    ]
  }}]
}}"#,
        bin.len(),
        views.join(", ")
    );
    let path = dir.join("anim.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

fn load(options: LoadOptions) -> Scene {
    let dir = tempfile::tempdir().unwrap();
    let path = write_file(dir.path());
    load_with(&path, &options)
        .unwrap_or_else(|e| panic!("{e}"))
        .0
}

fn motion_of(scene: &Scene, target: MotionTarget) -> &Motion {
    scene.motion.iter().find(|m| m.target == target).unwrap()
}

#[test]
fn without_time_or_shutter_the_scene_is_at_rest() {
    let s = load(LoadOptions::default());
    assert!(s.motion.is_empty());
    assert_eq!(s.instances[0].world_from_object, prism_math::Mat4::IDENTITY);
    assert_eq!(s.camera.position(), Vec3::new(0.0, 0.0, 5.0));
}

#[test]
fn time_t_renders_the_instant_t() {
    let s = load(LoadOptions {
        time: Some(0.25),
        ..LoadOptions::default()
    });
    assert!(s.motion.is_empty(), "no shutter, no motion blur");
    let m = s.instances[0].world_from_object;
    // LINEAR translation: x = 2 · 0.25; STEP rotation: still the first key.
    assert!((m.w_axis.truncate() - Vec3::new(0.5, 0.0, 0.0)).length() < 1e-6);
    assert!(m.x_axis.truncate().abs_diff_eq(Vec3::X, 1e-6));
    // CUBICSPLINE with zero tangents: smoothstep(0.25) = 0.15625 of the way.
    assert!((s.camera.position() - Vec3::new(0.15625, 0.0, 5.0)).length() < 1e-5);
}

#[test]
fn a_shutter_samples_the_animation_into_keys_around_the_frame_time() {
    let s = load(LoadOptions {
        time: Some(0.5),
        shutter: Some([-0.25, 0.75]),
        ..LoadOptions::default()
    });
    assert_eq!(
        (s.camera.shutter_open, s.camera.shutter_close),
        (0.25, 1.25)
    );
    let inst = motion_of(&s, MotionTarget::Instance(0));
    assert_eq!(inst.keys.first().unwrap().time, 0.25);
    assert_eq!(inst.keys.last().unwrap().time, 1.25);
    assert!(inst.keys.len() >= 17, "{} keys", inst.keys.len());
    for k in &inst.keys {
        let x = 2.0 * k.time.min(1.0);
        assert!(
            (k.translation - Vec3::new(x, 0.0, 0.0)).length() < 1e-5,
            "{k:?}"
        );
        // STEP: the quarter turn from t = 1 on.
        let turned = k.time >= 1.0;
        let expected = if turned {
            Quat::from_rotation_y(std::f32::consts::FRAC_PI_2)
        } else {
            Quat::IDENTITY
        };
        assert!(k.rotation.dot(expected).abs() > 0.9999, "{k:?}");
    }
    // The step happens at the animation's own key t = 1, which is one of the keys, so the
    // sampled motion jumps within one sample interval.
    assert!(inst.keys.iter().any(|k| k.time == 1.0));
    let cam = motion_of(&s, MotionTarget::Camera);
    let smooth = |t: f32| {
        let t = t.clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    };
    for k in &cam.keys {
        assert!((k.translation.x - smooth(k.time)).abs() < 1e-5, "{k:?}");
        assert_eq!(k.scale, Vec3::ONE);
    }
    // The instance is placed at the frame time.
    let m = s.instances[0].world_from_object;
    assert!((m.w_axis.x - 1.0).abs() < 1e-6);
}
