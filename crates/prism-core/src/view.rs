//! The camera, as a core sees it.

use prism_math::{Mat4, Vec3};

/// A camera: a thin lens of radius `aperture_radius` focused at `focus_distance`, which with
/// aperture 0 is a pinhole. In its own frame it sits at the origin looking down −Z with +Y up
/// (glTF's convention); `world_from_camera` places it (rotation and translation only).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Camera space → world space, a rigid transform.
    pub world_from_camera: Mat4,
    /// Vertical field of view in radians, in `(0, π)`.
    pub fov_y: f32,
    /// Radius of the lens aperture in scene units; 0 for a pinhole (everything sharp).
    pub aperture_radius: f32,
    /// Distance along the view direction of the plane in focus, scene units, > 0.
    pub focus_distance: f32,
    /// When the shutter opens, seconds. Camera rays sample times in `[shutter_open,
    /// shutter_close]` (the `cook` integrator); the `whitted` integrator renders the instant
    /// `shutter_open`.
    pub shutter_open: f32,
    /// When the shutter closes, seconds, ≥ `shutter_open` (equal: no motion blur).
    pub shutter_close: f32,
}

impl View {
    /// A camera at `position` looking at `target`, with `up` as the approximate up direction.
    /// Returns `None` when the three do not define a frame (target at position, or `up`
    /// parallel to the view direction) or `fov_y` is outside `(0, π)`.
    pub fn look_at(position: Vec3, target: Vec3, up: Vec3, fov_y: f32) -> Option<Self> {
        let fov_ok = fov_y > 0.0 && fov_y < std::f32::consts::PI;
        if !fov_ok || !position.is_finite() || !target.is_finite() || !up.is_finite() {
            return None;
        }
        let forward = (target - position).try_normalize()?;
        let right = forward.cross(up);
        // `up` within ~0.006° of the view direction gives no usable frame.
        if right.length() < 1e-4 * up.length() {
            return None;
        }
        let right = right.normalize();
        let true_up = right.cross(forward);
        let world_from_camera = Mat4::from_cols(
            right.extend(0.0),
            true_up.extend(0.0),
            (-forward).extend(0.0),
            position.extend(1.0),
        );
        Some(Self {
            world_from_camera,
            fov_y,
            aperture_radius: 0.0,
            focus_distance: (target - position).length(),
            shutter_open: 0.0,
            shutter_close: 0.0,
        })
    }

    /// This camera with a thin lens of radius `aperture_radius` focused at `focus_distance`.
    pub fn with_lens(self, aperture_radius: f32, focus_distance: f32) -> Self {
        Self {
            aperture_radius,
            focus_distance,
            ..self
        }
    }

    /// This camera with the shutter open over `[open, close]` seconds.
    pub fn with_shutter(self, open: f32, close: f32) -> Self {
        Self {
            shutter_open: open,
            shutter_close: close,
            ..self
        }
    }

    /// The height of the sensor the f-number refers to: 24 mm, a full-frame ("35 mm") sensor,
    /// in scene units of metres (docs/design.md).
    pub const SENSOR_HEIGHT: f32 = 0.024;

    /// The aperture radius of f-number `n` for this camera's field of view: the focal length
    /// of a lens that gives `fov_y` on a [`View::SENSOR_HEIGHT`] sensor is
    /// `f = (h/2) / tan(fov_y/2)`, and the aperture diameter is `f / n`.
    pub fn aperture_radius_for_f_number(&self, n: f32) -> f32 {
        let focal_length = 0.5 * Self::SENSOR_HEIGHT / (0.5 * self.fov_y).tan();
        0.5 * focal_length / n
    }

    /// The camera's position in the world.
    pub fn position(&self) -> Vec3 {
        self.world_from_camera.w_axis.truncate()
    }
}
