//! `cook` motion blur: a frame over the shutter is the mean of the frames at its instants.

mod common;
use common::*;
use prism_core::*;
use prism_math::Quat;

/// A sphere rolling 0.8 m across the shutter, lit from above and behind the camera: the
/// blurred frame equals the average of 32 still frames at the instants of the shutter.
#[test]
fn a_blurred_frame_is_the_mean_of_its_instants() {
    let base = View::look_at(
        Vec3::new(0.0, 1.5, 6.5),
        Vec3::new(-1.5, 0.4, 1.0),
        Vec3::Y,
        0.3,
    )
    .unwrap();
    let mut core = core_with(
        &[diffuse(Rgb::WHITE)],
        &[sphere(Vec3::new(-1.9, 0.4, 1.0), 0.4, 0)],
        &[Light::Directional {
            direction: Vec3::new(0.0, -1.0, -1.0).normalize(),
            irradiance: Rgb::splat(std::f32::consts::PI),
        }],
        Rgb::BLACK,
        base,
    );
    core.set_motion(&[Motion {
        target: MotionTarget::Shape(0),
        keys: vec![
            TransformKey {
                time: 0.0,
                translation: Vec3::ZERO,
                rotation: Quat::IDENTITY,
                scale: Vec3::ONE,
            },
            TransformKey {
                time: 1.0,
                translation: Vec3::new(0.8, 0.0, 0.0),
                rotation: Quat::IDENTITY,
                scale: Vec3::ONE,
            },
        ],
    }])
    .unwrap();
    let (w, h) = (24u32, 16u32);
    let render = |core: &mut prism_cpu::CpuCore, view: View, spp: u32| {
        core.set_view(&view).unwrap();
        let mut fb = FrameBuffer::new(w, h).unwrap();
        let s = RenderSettings {
            spp,
            jitter: true,
            integrator: IntegratorKind::Cook,
            filter: PixelFilter::Box { radius: 0.5 },
            ..Default::default()
        };
        core.render(&s, &mut fb, &NoProgress).unwrap();
        fb.to_rgb()
    };
    let blurred = render(&mut core, base.with_shutter(0.0, 1.0), 256);
    let mut mean = vec![0.0f64; (w * h) as usize];
    let n = 32;
    for k in 0..n {
        let t = (k as f32 + 0.5) / n as f32;
        let img = render(&mut core, base.with_shutter(t, t), 64);
        for (m, p) in mean.iter_mut().zip(&img) {
            *m += p.g as f64 / n as f64;
        }
    }
    let diffs: Vec<f64> = blurred
        .iter()
        .zip(&mean)
        .map(|(a, b)| (a.g as f64 - b).abs())
        .collect();
    let worst = diffs.iter().cloned().fold(0.0, f64::max);
    let average = diffs.iter().sum::<f64>() / diffs.len() as f64;
    assert!(
        worst < 0.06 && average < 0.01,
        "worst {worst:.4}, mean {average:.4}"
    );
    let covered = mean.iter().filter(|&&m| m > 0.01).count();
    assert!(covered > 60, "the ball smears over {covered} pixels");
}
