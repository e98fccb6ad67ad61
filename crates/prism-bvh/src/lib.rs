//! Prism's acceleration structures, and the triangle intersection kernel they call.

pub mod triangle;

pub use triangle::{TriangleHit, WatertightRay, intersect_triangle};
