//! The pinhole camera: image positions to primary rays.

use prism_core::View;
use prism_math::{Mat4, Ray, Vec2, Vec3};

/// A pinhole camera for a given image size.
#[derive(Clone, Copy, Debug)]
pub struct PinholeCamera {
    world_from_camera: Mat4,
    /// Half-extent of the image plane at distance 1, horizontally and vertically.
    half_extent: Vec2,
    image_size: Vec2,
}

impl PinholeCamera {
    /// The camera of `view` rendering a `width × height` image (square pixels; the vertical
    /// field of view is kept, the horizontal one follows the aspect ratio).
    pub fn new(view: &View, width: u32, height: u32) -> Self {
        let tan_half = (0.5 * view.fov_y).tan();
        let aspect = width as f32 / height as f32;
        Self {
            world_from_camera: view.world_from_camera,
            half_extent: Vec2::new(tan_half * aspect, tan_half),
            image_size: Vec2::new(width as f32, height as f32),
        }
    }

    /// The ray through image position `raster` (pixels, `(0,0)` the top-left corner of the
    /// image, `(x + 0.5, y + 0.5)` the centre of pixel `(x, y)`), unit direction.
    #[inline]
    pub fn ray(&self, raster: Vec2) -> Ray {
        let ndc = raster / self.image_size; // [0,1]², y down
        let x = (2.0 * ndc.x - 1.0) * self.half_extent.x;
        let y = (1.0 - 2.0 * ndc.y) * self.half_extent.y;
        let dir = self
            .world_from_camera
            .transform_vector3(Vec3::new(x, y, -1.0))
            .normalize();
        Ray::new(self.world_from_camera.w_axis.truncate(), dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_at_the_target_and_corners_span_the_fov() {
        let view = View::look_at(
            Vec3::new(0.0, 1.0, 5.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::Y,
            1.0,
        )
        .unwrap();
        let cam = PinholeCamera::new(&view, 200, 100);
        let c = cam.ray(Vec2::new(100.0, 50.0));
        assert!((c.dir - Vec3::NEG_Z).length() < 1e-6);
        assert_eq!(c.origin, Vec3::new(0.0, 1.0, 5.0));
        let top = cam.ray(Vec2::new(100.0, 0.0));
        assert!((top.dir.angle_between(c.dir) - 0.5).abs() < 1e-5);
        assert!(top.dir.y > 0.0, "row 0 is the top of the image");
        let right = cam.ray(Vec2::new(200.0, 50.0));
        assert!(right.dir.x > 0.0, "+x is to the right");
    }
}
