//! The camera: image positions (and lens positions) to primary rays.

use prism_bvh::F32x4;
use prism_core::{Motion, View};
use prism_math::{Mat4, Ray, Vec2, Vec3, sampling::concentric_disk};

/// A thin-lens camera for a given image size; with aperture 0 a pinhole. It may move over the
/// shutter ([`Camera::with_motion`]).
#[derive(Clone, Debug)]
pub struct Camera {
    world_from_camera: Mat4,
    /// Keyframed `world_from_camera`, replacing the view's when set.
    motion: Option<Motion>,
    /// Half-extent of the image plane at distance 1, horizontally and vertically.
    half_extent: Vec2,
    image_size: Vec2,
    aperture_radius: f32,
    focus_distance: f32,
    /// When the shutter opens: the instant of the pinhole rays of [`Camera::shutter_ray`].
    shutter_open: f32,
}

impl Camera {
    /// The camera of `view` rendering a `width × height` image (square pixels; the vertical
    /// field of view is kept, the horizontal one follows the aspect ratio).
    pub fn new(view: &View, width: u32, height: u32) -> Self {
        let tan_half = (0.5 * view.fov_y).tan();
        let aspect = width as f32 / height as f32;
        Self {
            world_from_camera: view.world_from_camera,
            motion: None,
            half_extent: Vec2::new(tan_half * aspect, tan_half),
            image_size: Vec2::new(width as f32, height as f32),
            aperture_radius: view.aperture_radius,
            focus_distance: view.focus_distance,
            shutter_open: view.shutter_open,
        }
    }

    /// The pinhole ray through `raster` at the instant the shutter opens, from where the
    /// camera's motion puts it then: the camera ray of the integrators that sample neither lens
    /// nor shutter (`whitted`, the debug views). Without motion exactly [`Camera::ray`] with
    /// that time.
    #[inline]
    pub fn shutter_ray(&self, raster: Vec2) -> Ray {
        match &self.motion {
            None => self.ray(raster).at_time(self.shutter_open),
            Some(m) => {
                let still = Camera {
                    world_from_camera: m.at(self.shutter_open).matrix(),
                    motion: None,
                    ..*self
                };
                still.ray(raster).at_time(self.shutter_open)
            }
        }
    }

    /// [`Camera::shutter_ray`] through four image positions at once, bit for bit: for a camera
    /// that does not move, each lane repeats the operations of [`Camera::ray`] in their order
    /// (IEEE `+ − × ÷ √` per lane, no fused or approximate ones), with the divisions and square
    /// root that dominate a pinhole ray shared by the four in one SIMD instruction
    /// ([`prism_bvh::F32x4`]); a moving camera takes the four one by one.
    #[inline]
    pub fn shutter_rays(&self, raster: [Vec2; 4]) -> [Ray; 4] {
        if self.motion.is_some() {
            return raster.map(|r| self.shutter_ray(r));
        }
        let lanes = |f: fn(Vec2) -> f32| F32x4::new(raster.map(f));
        let splat = F32x4::splat;
        // `film_direction`: ndc = raster / image_size, then x and y on the plane z = −1.
        let ndc_x = lanes(|r| r.x) / splat(self.image_size.x);
        let ndc_y = lanes(|r| r.y) / splat(self.image_size.y);
        let x = (splat(2.0) * ndc_x - splat(1.0)) * splat(self.half_extent.x);
        let y = (splat(1.0) - splat(2.0) * ndc_y) * splat(self.half_extent.y);
        let z = splat(-1.0);
        // `Mat4::transform_vector3`: x_axis·x, then y_axis·y + that, then z_axis·z + that.
        let m = &self.world_from_camera;
        let row = |c: usize| {
            let a = splat(m.x_axis[c]) * x;
            let a = splat(m.y_axis[c]) * y + a;
            splat(m.z_axis[c]) * z + a
        };
        let (dx, dy, dz) = (row(0), row(1), row(2));
        // `Vec3::normalize`: d · (1 / √((dx² + dy²) + dz²)).
        let recip = splat(1.0) / (dx * dx + dy * dy + dz * dz).sqrt();
        let (dx, dy, dz) = (
            (dx * recip).to_array(),
            (dy * recip).to_array(),
            (dz * recip).to_array(),
        );
        let origin = m.w_axis.truncate();
        std::array::from_fn(|i| {
            Ray::new(origin, Vec3::new(dx[i], dy[i], dz[i])).at_time(self.shutter_open)
        })
    }

    /// Whether the camera moves over the shutter ([`Camera::with_motion`]).
    #[inline]
    pub fn moves(&self) -> bool {
        self.motion.is_some()
    }

    /// [`Camera::shutter_ray`] through the image positions `(raster_x[i], raster_y[i])` of a
    /// camera that does not move ([`Camera::moves`] false; a moving one is placed where it
    /// stands in the view), into `out[i]`, bit for bit: the operations of
    /// [`Camera::shutter_rays`] (those of [`Camera::ray`] in their order, IEEE `+ − × ÷ √`
    /// only), four lanes at a time in [`F32x4`]; `N` is a multiple of four.
    #[inline(always)]
    pub fn still_rays<const N: usize>(
        &self,
        raster_x: &[f32; N],
        raster_y: &[f32; N],
        out: &mut [Ray; N],
    ) {
        const { assert!(N.is_multiple_of(4), "whole groups of four lanes") };
        let splat = F32x4::splat;
        let m = &self.world_from_camera;
        let (ix, iy) = (splat(self.image_size.x), splat(self.image_size.y));
        let (hx, hy) = (splat(self.half_extent.x), splat(self.half_extent.y));
        // `Mat4::transform_vector3`'s factors, with z = −1 the same for every lane (its
        // products made once: `m·(−1)` is exactly `−m`, zeros and infinities included).
        let axis = |c: usize| (splat(m.x_axis[c]), splat(m.y_axis[c]), splat(-m.z_axis[c]));
        let axes = [axis(0), axis(1), axis(2)];
        let origin = m.w_axis.truncate();
        for q in 0..N / 4 {
            let lanes = |v: &[f32; N]| F32x4::new(std::array::from_fn(|i| v[4 * q + i]));
            // `film_direction`: ndc = raster / image_size, then x and y on the plane z = −1.
            let x = (splat(2.0) * (lanes(raster_x) / ix) - splat(1.0)) * hx;
            let y = (splat(1.0) - splat(2.0) * (lanes(raster_y) / iy)) * hy;
            // `Mat4::transform_vector3`: x_axis·x, then y_axis·y + that, then z_axis·z + that.
            let [dx, dy, dz] = axes.map(|(mx, my, mz)| mz + (my * y + mx * x));
            // `Vec3::normalize`: d · (1 / √((dx² + dy²) + dz²)).
            let recip = splat(1.0) / (dx * dx + dy * dy + dz * dz).sqrt();
            let (dx, dy, dz) = (
                (dx * recip).to_array(),
                (dy * recip).to_array(),
                (dz * recip).to_array(),
            );
            for (i, ray) in out[4 * q..4 * q + 4].iter_mut().enumerate() {
                let dir = Vec3::new(dx[i], dy[i], dz[i]);
                *ray = Ray::new(origin, dir).at_time(self.shutter_open);
            }
        }
    }

    /// Camera-space direction (not normalised, `z = −1`) through image position `raster`.
    #[inline]
    fn film_direction(&self, raster: Vec2) -> Vec3 {
        let ndc = raster / self.image_size; // [0,1]², y down
        let x = (2.0 * ndc.x - 1.0) * self.half_extent.x;
        let y = (1.0 - 2.0 * ndc.y) * self.half_extent.y;
        Vec3::new(x, y, -1.0)
    }

    /// The ray through image position `raster` (pixels, `(0,0)` the top-left corner of the
    /// image, `(x + 0.5, y + 0.5)` the centre of pixel `(x, y)`) from the lens centre: the
    /// pinhole ray, unit direction.
    #[inline]
    pub fn ray(&self, raster: Vec2) -> Ray {
        let dir = self
            .world_from_camera
            .transform_vector3(self.film_direction(raster))
            .normalize();
        Ray::new(self.world_from_camera.w_axis.truncate(), dir)
    }

    /// The ray through image position `raster` from lens position `lens ∈ [0,1)²` (mapped
    /// uniformly onto the aperture disk by the concentric map): it starts on the lens and
    /// passes through the point of the focus plane (at distance `focus_distance` along the
    /// view axis) that the pinhole ray reaches. So that plane is sharp and a point at depth z
    /// is blurred over a disk of diameter `2·aperture·|z − focus| / focus` in the world, i.e.
    /// `2·aperture·|z − focus| / (focus·z)` on the image plane at distance 1 — the thin-lens
    /// circle of confusion (Potmesil & Chakravarty 1981; pbrt-v4 §5.2.3). With aperture 0 it
    /// is exactly [`Camera::ray`].
    #[inline]
    pub fn lens_ray(&self, raster: Vec2, lens: Vec2) -> Ray {
        self.lens_ray_from(&self.world_from_camera, raster, lens)
    }

    /// [`Camera::lens_ray`] for a camera placed by `m` (camera → world).
    #[inline]
    fn lens_ray_from(&self, m: &Mat4, raster: Vec2, lens: Vec2) -> Ray {
        if self.aperture_radius == 0.0 {
            let dir = m.transform_vector3(self.film_direction(raster)).normalize();
            return Ray::new(m.w_axis.truncate(), dir);
        }
        let focus_point = self.focus_distance * self.film_direction(raster);
        let on_lens = (self.aperture_radius * concentric_disk(lens)).extend(0.0);
        let dir = (focus_point - on_lens).normalize();
        Ray::new(m.transform_point3(on_lens), m.transform_vector3(dir))
    }

    /// This camera moving by `motion` (keys of `world_from_camera`, rigid; as
    /// [`crate::world::World::camera_motion`] holds it), or standing still at the view's
    /// placement with `None`.
    pub fn with_motion(self, motion: Option<Motion>) -> Self {
        Self { motion, ..self }
    }

    /// [`Camera::lens_ray`] at instant `time`: the camera is where its motion puts it then
    /// (the view's placement when it does not move), and the ray carries `time`, so the
    /// geometry it meets is where it is at that instant too (Cook et al. 1984: each ray
    /// samples one instant of the shutter).
    #[inline]
    pub fn lens_ray_at(&self, raster: Vec2, lens: Vec2, time: f32) -> Ray {
        match &self.motion {
            None => self.lens_ray(raster, lens),
            Some(m) => self.lens_ray_from(&m.at(time).matrix(), raster, lens),
        }
        .at_time(time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> View {
        View::look_at(
            Vec3::new(0.0, 1.0, 5.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::Y,
            1.0,
        )
        .unwrap()
    }

    #[test]
    fn centre_ray_looks_at_the_target_and_corners_span_the_fov() {
        let cam = Camera::new(&view(), 200, 100);
        let c = cam.ray(Vec2::new(100.0, 50.0));
        assert!((c.dir - Vec3::NEG_Z).length() < 1e-6);
        assert_eq!(c.origin, Vec3::new(0.0, 1.0, 5.0));
        let top = cam.ray(Vec2::new(100.0, 0.0));
        assert!((top.dir.angle_between(c.dir) - 0.5).abs() < 1e-5);
        assert!(top.dir.y > 0.0, "row 0 is the top of the image");
        let right = cam.ray(Vec2::new(200.0, 50.0));
        assert!(right.dir.x > 0.0, "+x is to the right");
    }

    #[test]
    fn lens_rays_meet_on_the_focus_plane_and_spread_by_the_thin_lens_formula() {
        let (aperture, focus) = (0.2f32, 3.0f32);
        let cam = Camera::new(&view().with_lens(aperture, focus), 200, 100);
        assert_eq!(
            cam.lens_ray(Vec2::new(30.0, 70.0), Vec2::new(0.1, 0.9))
                .origin
                .z,
            5.0
        );
        let raster = Vec2::new(130.0, 40.0);
        let pinhole = cam.ray(raster);
        // Where the pinhole ray crosses the focus plane z = 5 − focus, all lens rays cross.
        let focus_point = pinhole.at(focus / -pinhole.dir.z);
        for lens in [
            Vec2::new(0.0, 0.0),
            Vec2::new(0.99, 0.5),
            Vec2::new(0.3, 0.8),
        ] {
            let r = cam.lens_ray(raster, lens);
            assert!((r.origin - Vec3::new(0.0, 1.0, 5.0)).length() <= aperture + 1e-6);
            let p = r.at((r.origin.z - focus_point.z) / -r.dir.z);
            assert!(
                (p - focus_point).length() < 1e-5,
                "{p:?} vs {focus_point:?}"
            );
            // At depth z the rays spread over the circle of confusion 2·a·|z − f| / f around
            // the pinhole ray's point (similar triangles through the focus point).
            let z = 7.0f32;
            let spread = (r.at(z / -r.dir.z) - pinhole.at(z / -pinhole.dir.z)).length();
            let lens_offset = (r.origin - pinhole.origin).length();
            assert!(
                (spread - lens_offset * (z - focus) / focus).abs() < 1e-4,
                "{spread}"
            );
        }
        // A zero aperture is exactly the pinhole.
        let pin = Camera::new(&view(), 200, 100);
        assert_eq!(pin.lens_ray(raster, Vec2::new(0.7, 0.2)), pin.ray(raster));
    }

    /// The four-lane pinhole rays are the one-ray ones bit for bit, for cameras in several
    /// orientations and image sizes, at raster positions over and beyond the image, and for a
    /// moving camera.
    #[test]
    fn four_rays_at_once_are_the_single_rays_bit_for_bit() {
        let bits = |r: &Ray| {
            (
                r.origin.to_array().map(f32::to_bits),
                r.dir.to_array().map(f32::to_bits),
                r.t_max.to_bits(),
                r.time.to_bits(),
            )
        };
        let views = [
            view(),
            View::look_at(
                Vec3::new(0.0, 1.6, 6.5),
                Vec3::new(0.2, 0.9, -1.0),
                Vec3::Y,
                40f32.to_radians(),
            )
            .unwrap(),
            View::look_at(
                Vec3::new(-278.0, 273.0, 800.0),
                Vec3::new(-250.0, 300.0, -1.0),
                Vec3::new(0.1, 1.0, 0.0),
                0.3,
            )
            .unwrap(),
        ];
        let mut cameras: Vec<Camera> = Vec::new();
        for v in &views {
            for (w, h) in [(800, 512), (333, 97), (1, 1)] {
                cameras.push(Camera::new(v, w, h));
            }
        }
        let key = |time: f32, x: f32, angle: f32| prism_core::TransformKey {
            time,
            translation: Vec3::new(x, 1.0, 5.0),
            rotation: prism_math::Quat::from_rotation_y(angle),
            scale: Vec3::ONE,
        };
        let moving = Motion {
            target: prism_core::MotionTarget::Camera,
            keys: vec![key(0.0, 0.0, 0.0), key(1.0, 2.0, 0.4)],
        };
        cameras.push(Camera::new(&views[0], 64, 48).with_motion(Some(moving)));
        let mut next = crate::test_rng::stream(0x2545_f491_4f6c_dd1du64);
        for cam in &cameras {
            let size = cam.image_size;
            for _ in 0..500 {
                let raster: [Vec2; 4] = std::array::from_fn(|_| {
                    Vec2::new(next() * 1.2 - 0.1, next() * 1.2 - 0.1) * size
                });
                let four = cam.shutter_rays(raster);
                for (r, ray) in raster.iter().zip(&four) {
                    assert_eq!(bits(ray), bits(&cam.shutter_ray(*r)), "{r:?}");
                }
                if !cam.moves() {
                    let mut lanes = [Ray::new(Vec3::ZERO, Vec3::ZERO); 4];
                    cam.still_rays(&raster.map(|r| r.x), &raster.map(|r| r.y), &mut lanes);
                    for (r, ray) in raster.iter().zip(&lanes) {
                        assert_eq!(bits(ray), bits(&cam.shutter_ray(*r)), "{r:?}");
                    }
                }
            }
        }
    }
}
