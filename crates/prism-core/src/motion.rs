//! Motion over the shutter: keyframed transforms of instances, shapes and the camera
//! (Cook, Porter & Carpenter 1984, "motion blur").

use prism_math::{Mat4, Quat, Vec3};

/// A transform at one instant, as translation, rotation and scale (applied scale first, then
/// rotation, then translation: `M = T · R · S`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransformKey {
    /// The instant, seconds.
    pub time: f32,
    /// Translation.
    pub translation: Vec3,
    /// Rotation, a unit quaternion.
    pub rotation: Quat,
    /// Scale per axis, each ≠ 0.
    pub scale: Vec3,
}

impl TransformKey {
    /// The matrix `T · R · S` of this key.
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// What a [`Motion`] moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MotionTarget {
    /// The camera: the keys give `world_from_camera` (rotation and translation only).
    Camera,
    /// Instance `i` of [`crate::RenderCore::set_instances`]: the keys give its
    /// `world_from_object`, replacing the static one.
    Instance(u32),
    /// Shape `i` of [`crate::RenderCore::set_shapes`]: the keys give a transform applied to the
    /// shape's world-space geometry (translation only for shapes, so they keep their form).
    Shape(u32),
}

/// A keyframed motion: at time `t` the target's transform interpolates the two keys around
/// `t` — translation and scale linearly, rotation by quaternion slerp — and holds the first
/// (last) key before (after) them.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// What moves.
    pub target: MotionTarget,
    /// At least one key, in increasing time order.
    pub keys: Vec<TransformKey>,
}

impl Motion {
    /// The interpolated transform at `time` (`keys` must not be empty).
    pub fn at(&self, time: f32) -> TransformKey {
        let keys = &self.keys;
        let first = keys[0];
        if time <= first.time || keys.len() == 1 {
            return TransformKey { time, ..first };
        }
        let last = keys[keys.len() - 1];
        if time >= last.time {
            return TransformKey { time, ..last };
        }
        let i = keys.partition_point(|k| k.time <= time);
        let (a, b) = (keys[i - 1], keys[i]);
        let span = b.time - a.time;
        let s = if span > 0.0 {
            (time - a.time) / span
        } else {
            1.0
        };
        TransformKey {
            time,
            translation: a.translation.lerp(b.translation, s),
            rotation: a.rotation.slerp(b.rotation, s).normalize(),
            scale: a.scale.lerp(b.scale, s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_between_keys_and_holds_outside() {
        let key = |time: f32, x: f32, angle: f32| TransformKey {
            time,
            translation: Vec3::new(x, 0.0, 0.0),
            rotation: Quat::from_rotation_y(angle),
            scale: Vec3::ONE,
        };
        let m = Motion {
            target: MotionTarget::Instance(0),
            keys: vec![key(0.0, 0.0, 0.0), key(1.0, 2.0, 1.0)],
        };
        assert_eq!(m.at(-1.0).translation, Vec3::ZERO);
        assert_eq!(m.at(5.0).translation, Vec3::new(2.0, 0.0, 0.0));
        let mid = m.at(0.5);
        assert!((mid.translation.x - 1.0).abs() < 1e-6);
        assert!(mid.rotation.angle_between(Quat::from_rotation_y(0.5)) < 1e-4);
    }
}
