//! The viewer's camera rig: fly (position + yaw/pitch) or orbit around the scene centre.
//!
//! The rig keeps the current [`View`] exactly: until the camera moves it is the scene's own
//! camera (so an unmoved viewer renders what `prism render` renders, bit for bit), and a
//! `look-at` puts in exactly what a scene file's `[camera]` would give.

use prism_core::{Vec3, View};

/// Degrees of pitch the rig stops short of straight up or down.
const MAX_PITCH_DEG: f32 = 89.0;
/// The narrowest and widest vertical fields of view, degrees.
pub const FOV_RANGE_DEG: (f32, f32) = (5.0, 150.0);

/// A fly/orbit camera.
#[derive(Clone, Debug)]
pub struct CameraRig {
    home: View,
    view: View,
    position: Vec3,
    yaw: f32,
    pitch: f32,
    /// Whether mouse look orbits around [`CameraRig::centre`] instead of turning in place.
    pub orbit: bool,
    /// The pivot of orbit mode (the centre of the scene's bounds).
    pub centre: Vec3,
    /// Flying speed, scene units per second.
    pub speed: f32,
}

fn forward(yaw: f32, pitch: f32) -> Vec3 {
    Vec3::new(
        pitch.cos() * yaw.sin(),
        pitch.sin(),
        -pitch.cos() * yaw.cos(),
    )
}

impl CameraRig {
    /// A rig starting (and resetting) at `home`, orbiting `centre`, flying at `speed`.
    pub fn new(home: View, centre: Vec3, speed: f32) -> Self {
        let mut rig = Self {
            home,
            view: home,
            position: Vec3::ZERO,
            yaw: 0.0,
            pitch: 0.0,
            orbit: false,
            centre,
            speed,
        };
        rig.derive();
        rig
    }

    /// The current camera.
    pub fn view(&self) -> View {
        self.view
    }

    /// The scene's camera, which [`CameraRig::reset`] returns to.
    pub fn home(&self) -> View {
        self.home
    }

    /// Back to the scene's camera (orbit mode is kept).
    pub fn reset(&mut self) {
        self.view = self.home;
        self.derive();
    }

    /// Position, yaw and pitch from the exact view.
    fn derive(&mut self) {
        let f = -self.view.world_from_camera.z_axis.truncate().normalize();
        self.position = self.view.position();
        self.yaw = f.x.atan2(-f.z);
        self.pitch = f.y.clamp(-1.0, 1.0).asin();
    }

    /// The view from position, yaw and pitch.
    /// The lens and the shutter are kept.
    fn rebuild(&mut self) {
        let limit = MAX_PITCH_DEG.to_radians();
        self.pitch = self.pitch.clamp(-limit, limit);
        let f = forward(self.yaw, self.pitch);
        if let Some(v) = View::look_at(self.position, self.position + f, Vec3::Y, self.view.fov_y) {
            self.view = View {
                world_from_camera: v.world_from_camera,
                ..self.view
            };
        }
    }

    /// Moves by `d` in the camera's own frame: `x` right, `y` up (world up), `z` backward.
    /// In orbit mode, `z` changes the distance to the centre instead.
    pub fn translate(&mut self, d: Vec3) {
        let f = forward(self.yaw, self.pitch);
        let right = f.cross(Vec3::Y).normalize_or_zero();
        if self.orbit {
            let r = (self.position - self.centre).length();
            let r = (r + d.z).max(1e-3);
            self.position = self.centre - f * r;
            self.position += right * d.x + Vec3::Y * d.y;
            self.centre += right * d.x + Vec3::Y * d.y;
        } else {
            self.position += right * d.x + Vec3::Y * d.y - f * d.z;
        }
        self.rebuild();
    }

    /// Turns by `yaw` (to the right) and `pitch` (up), radians; in orbit mode the camera
    /// swings around the centre, keeping it in view.
    pub fn turn(&mut self, yaw: f32, pitch: f32) {
        if self.orbit {
            let r = (self.position - self.centre).length();
            self.yaw += yaw;
            self.pitch -= pitch;
            self.rebuild_pitch_only();
            self.position = self.centre - forward(self.yaw, self.pitch) * r;
        } else {
            self.yaw += yaw;
            self.pitch += pitch;
        }
        self.rebuild();
    }

    fn rebuild_pitch_only(&mut self) {
        let limit = MAX_PITCH_DEG.to_radians();
        self.pitch = self.pitch.clamp(-limit, limit);
    }

    /// Switches orbit mode; entering it turns the camera to face the centre.
    pub fn set_orbit(&mut self, on: bool) {
        self.orbit = on;
        if on {
            let f = (self.centre - self.position).normalize_or_zero();
            if f != Vec3::ZERO {
                self.yaw = f.x.atan2(-f.z);
                self.pitch = f.y.clamp(-1.0, 1.0).asin();
                self.rebuild();
            }
        }
    }

    /// Sets the vertical field of view (degrees, clamped to [`FOV_RANGE_DEG`]).
    pub fn set_fov_deg(&mut self, deg: f32) {
        self.view.fov_y = deg.clamp(FOV_RANGE_DEG.0, FOV_RANGE_DEG.1).to_radians();
    }

    /// The vertical field of view, degrees.
    pub fn fov_deg(&self) -> f32 {
        self.view.fov_y.to_degrees()
    }

    /// Sets the thin lens's aperture radius (scene units; 0 = pinhole, negative or NaN
    /// become 0).
    pub fn set_aperture(&mut self, radius: f32) {
        self.view.aperture_radius = if radius > 0.0 && radius.is_finite() {
            radius
        } else {
            0.0
        };
    }

    /// Sets the distance of the plane in focus along the view axis; returns false (and
    /// changes nothing) unless it is finite and > 0.
    pub fn set_focus(&mut self, distance: f32) -> bool {
        let ok = distance > 0.0 && distance.is_finite();
        if ok {
            self.view.focus_distance = distance;
        }
        ok
    }

    /// The depth of `point` along the view axis (what the thin lens focuses by: the plane in
    /// focus is perpendicular to the axis, see `prism_cpu::camera::Camera::lens_ray`).
    pub fn axial_depth(&self, point: Vec3) -> f32 {
        let axis = -self.view.world_from_camera.z_axis.truncate();
        (point - self.view.position()).dot(axis)
    }

    /// Puts the camera at `position` looking at `target` (up +Y), as a scene file's camera
    /// (focused on the target, as a scene file without `focus_distance`); the aperture and
    /// the shutter are kept. Returns false (and changes nothing) when the two do not define
    /// a view.
    pub fn look_at(&mut self, position: Vec3, target: Vec3, fov_deg: Option<f32>) -> bool {
        let fov = fov_deg.map_or(self.view.fov_y, f32::to_radians);
        match View::look_at(position, target, Vec3::Y, fov) {
            Some(v) => {
                self.view = View {
                    aperture_radius: self.view.aperture_radius,
                    shutter_open: self.view.shutter_open,
                    shutter_close: self.view.shutter_close,
                    ..v
                };
                self.derive();
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rig() -> CameraRig {
        let home = View::look_at(
            Vec3::new(0.0, 1.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            40f32.to_radians(),
        )
        .unwrap();
        CameraRig::new(home, Vec3::ZERO, 1.0)
    }

    #[test]
    fn unmoved_rig_is_the_scene_camera_and_reset_returns_to_it() {
        let mut r = rig();
        assert_eq!(r.view(), r.home);
        r.translate(Vec3::new(0.5, 0.0, -1.0));
        r.turn(0.3, 0.1);
        assert_ne!(r.view(), r.home);
        r.reset();
        assert_eq!(r.view(), r.home);
    }

    #[test]
    fn forward_moves_along_the_view_direction() {
        let mut r = rig();
        let before = r.view().position();
        let f = -r.view().world_from_camera.z_axis.truncate();
        r.translate(Vec3::new(0.0, 0.0, -1.0));
        let moved = r.view().position() - before;
        assert!((moved - f).length() < 1e-5, "{moved:?} vs {f:?}");
    }

    #[test]
    fn orbit_keeps_the_centre_in_view_and_the_distance() {
        let mut r = rig();
        r.set_orbit(true);
        let d0 = (r.view().position() - r.centre).length();
        r.turn(0.7, 0.2);
        let v = r.view();
        let f = -v.world_from_camera.z_axis.truncate();
        let to_centre = (r.centre - v.position()).normalize();
        assert!((f - to_centre).length() < 1e-4);
        assert!(((v.position() - r.centre).length() - d0).abs() < 1e-4);
    }

    #[test]
    fn moving_keeps_the_lens_and_axial_depth_is_along_the_view_axis() {
        let mut r = rig();
        r.set_aperture(0.1);
        assert!(r.set_focus(2.5));
        assert!(!r.set_focus(0.0) && !r.set_focus(f32::NAN));
        r.translate(Vec3::new(0.5, 0.0, -1.0));
        r.turn(0.3, 0.1);
        r.set_orbit(true);
        r.turn(0.2, 0.0);
        assert_eq!(
            (r.view().aperture_radius, r.view().focus_distance),
            (0.1, 2.5)
        );
        r.set_aperture(-1.0);
        assert_eq!(r.view().aperture_radius, 0.0);
        // A point 3 units ahead and 4 to the side: depth 3, distance 5.
        let v = r.view();
        let (f, right) = (
            -v.world_from_camera.z_axis.truncate(),
            v.world_from_camera.x_axis.truncate(),
        );
        let p = v.position() + 3.0 * f + 4.0 * right;
        assert!((r.axial_depth(p) - 3.0).abs() < 1e-5);
    }

    #[test]
    fn look_at_matches_view_look_at() {
        let mut r = rig();
        let (p, t) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 0.5, 0.0));
        assert!(r.look_at(p, t, Some(35.0)));
        assert_eq!(
            r.view(),
            View::look_at(p, t, Vec3::Y, 35f32.to_radians()).unwrap()
        );
        assert!(!r.look_at(p, p, None));
    }
}
