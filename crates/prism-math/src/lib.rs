//! Prism's maths: the small vocabulary every other crate speaks.
//!
//! Geometry is `f32` ([`glam`] vectors; `Vec3A` in hot paths), colour is linear Rec. 709
//! RGB ([`Rgb`]). Right-handed coordinates, +Y up, cameras look down −Z (glTF's convention).

pub mod aabb;
pub mod frame;
pub mod offset;
pub mod ray;
pub mod rgb;
pub mod sampling;

pub use aabb::Aabb;
pub use frame::Frame;
pub use glam::{Mat3, Mat4, Quat, Vec2, Vec3, Vec3A, Vec4};
pub use offset::offset_ray_origin;
pub use ray::Ray;
pub use rgb::Rgb;
