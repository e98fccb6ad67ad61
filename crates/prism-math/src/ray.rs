//! A ray segment `P(t) = origin + t·dir` for `t` in `[0, t_max)`.

use glam::Vec3;

/// A ray segment. `dir` need not be unit length, but every ray Prism spawns has a unit
/// direction, so `t` is then a distance. Valid hits satisfy `0 < t < t_max`; robustness against
/// self-intersection comes from offsetting the origin ([`crate::offset_ray_origin`]), not from a
/// minimum `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Which way it goes.
    pub dir: Vec3,
    /// The far end of the segment (exclusive); `f32::INFINITY` for an unbounded ray.
    pub t_max: f32,
    /// The instant the ray samples, in the scene's time units (seconds): moving geometry is
    /// where it is at this time. 0 unless motion blur asks otherwise.
    pub time: f32,
}

impl Ray {
    /// An unbounded ray.
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Self {
            origin,
            dir,
            t_max: f32::INFINITY,
            time: 0.0,
        }
    }

    /// A ray segment ending (exclusively) at `t_max`.
    pub fn segment(origin: Vec3, dir: Vec3, t_max: f32) -> Self {
        Self {
            origin,
            dir,
            t_max,
            time: 0.0,
        }
    }

    /// This ray at instant `time` (see [`Ray::time`]).
    #[inline]
    pub fn at_time(self, time: f32) -> Self {
        Self { time, ..self }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }
}
