//! Keyframes of a placement that is a product of transforms (a node under animated parents,
//! an included instance under a moving include): sampled at chosen instants and split back
//! into translation, rotation and scale, the [`TransformKey`]s a core interpolates.

use prism_core::{Motion, TransformKey};
use prism_math::{Mat4, Quat};

/// The key of `m` at `time`, or `None` when `m` is not `T · R · S` (it shears: a rotated
/// non-uniform scale under another rotation), is not finite or is singular.
pub fn key_from_matrix(time: f32, m: &Mat4) -> Option<TransformKey> {
    if !m.is_finite() || m.determinant() == 0.0 {
        return None;
    }
    let (scale, rotation, translation) = m.to_scale_rotation_translation();
    let key = TransformKey {
        time,
        translation,
        rotation: rotation.normalize(),
        scale,
    };
    // Recomposition error, relative to the matrix's size: a shear shows as a large error.
    let size = m.to_cols_array().iter().fold(1.0f32, |a, v| a.max(v.abs()));
    let back = key.matrix().to_cols_array();
    let error = m
        .to_cols_array()
        .iter()
        .zip(back)
        .fold(0.0f32, |a, (x, y)| a.max((x - y).abs()));
    let finite = translation.is_finite() && key.rotation.is_finite() && scale.is_finite();
    (finite && error <= 1e-4 * size).then_some(key)
}

/// Keys of `world_at` at each of `times` (increasing). Consecutive rotations are kept in the
/// same hemisphere (`q` and `−q` are the same rotation), so that slerp between them takes the
/// short way the samples follow. `Err(time)` names the first instant whose placement is not
/// `T · R · S`.
pub fn sample(times: &[f32], world_at: impl Fn(f32) -> Mat4) -> Result<Vec<TransformKey>, f32> {
    let mut keys: Vec<TransformKey> = Vec::with_capacity(times.len());
    for &t in times {
        let mut key = key_from_matrix(t, &world_at(t)).ok_or(t)?;
        if let Some(prev) = keys.last()
            && prev.rotation.dot(key.rotation) < 0.0
        {
            key.rotation = -key.rotation;
        }
        keys.push(key);
    }
    Ok(keys)
}

/// The instants at which to sample a product involving the motions `motions`: every key time
/// of each, with `per_interval − 1` more evenly spaced inside each interval between
/// consecutive instants (a product of interpolated transforms is not the interpolation of the
/// products, so its path is followed by sampling).
pub fn sample_times(motions: &[&Motion], per_interval: u32) -> Vec<f32> {
    let mut times: Vec<f32> = motions
        .iter()
        .flat_map(|m| m.keys.iter().map(|k| k.time))
        .collect();
    times.sort_by(f32::total_cmp);
    times.dedup();
    let mut out = Vec::with_capacity(times.len() * per_interval as usize);
    for w in times.windows(2) {
        for j in 0..per_interval.max(1) {
            out.push(w[0] + (w[1] - w[0]) * j as f32 / per_interval.max(1) as f32);
        }
    }
    out.extend(times.last());
    out.dedup();
    out
}

/// Rotation `rotate_degrees = [x, y, z]` as a quaternion: `Rz · Ry · Rx`, the order of
/// `transform`.
pub fn euler_degrees(x: f32, y: f32, z: f32) -> Quat {
    Quat::from_rotation_z(z.to_radians())
        * Quat::from_rotation_y(y.to_radians())
        * Quat::from_rotation_x(x.to_radians())
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::MotionTarget;
    use prism_math::Vec3;

    #[test]
    fn keys_split_a_trs_matrix_and_refuse_a_shear() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(2.0, 0.5, 1.0),
            Quat::from_rotation_y(0.7),
            Vec3::new(1.0, 2.0, 3.0),
        );
        let k = key_from_matrix(0.5, &m).unwrap();
        assert!(k.matrix().abs_diff_eq(m, 1e-5));
        let shear = m * Mat4::from_rotation_z(0.8);
        assert!(key_from_matrix(0.5, &shear).is_none());
        assert!(key_from_matrix(0.0, &Mat4::ZERO).is_none());
    }

    #[test]
    fn sampling_follows_a_product_and_keeps_rotations_in_one_hemisphere() {
        let spin = Motion {
            target: MotionTarget::Instance(0),
            keys: [0.0f32, 1.0]
                .map(|t| TransformKey {
                    time: t,
                    translation: Vec3::ZERO,
                    rotation: Quat::from_rotation_y(3.0 * t),
                    scale: Vec3::ONE,
                })
                .to_vec(),
        };
        let times = sample_times(&[&spin], 8);
        assert_eq!(times.len(), 9);
        let offset = Mat4::from_translation(Vec3::new(2.0, 0.0, 0.0));
        let keys = sample(&times, |t| spin.at(t).matrix() * offset).unwrap();
        for w in keys.windows(2) {
            assert!(w[0].rotation.dot(w[1].rotation) > 0.0);
        }
        // The offset point sweeps an arc of radius 2, which the keys follow.
        let sampled = Motion {
            keys,
            ..spin.clone()
        };
        for i in 0..=20 {
            let t = i as f32 / 20.0;
            let p = sampled.at(t).matrix().transform_point3(Vec3::ZERO);
            assert!((p.length() - 2.0).abs() < 0.04, "t {t}: {p:?}");
        }
    }
}
