//! Prism's acceleration structures, and the triangle intersection kernel they call.
//!
//! - [`Bvh`]: a binary BVH over primitives given as boxes, built with the binned SAH
//!   ([`build`]), traversed with a closure that intersects one primitive. Serves as a BLAS
//!   over triangles or a TLAS over instances and analytic shapes. Refit for moving geometry.
//! - [`sbvh`]: the high-quality build ([`BuildQuality::High`]): the binned SAH with spatial
//!   splits (SBVH), for [`TriangleBvh8`].
//! - [`TriangleBvh`]: a [`Bvh`] over a triangle mesh with the positions stored in BVH order;
//!   the reference triangle accelerator.
//! - [`TriangleBvh8`]: the fast one: the BVH2 collapsed into 8-wide nodes tested with AVX2
//!   (runtime detection, scalar fallback), triangles in 4-wide SIMD groups; one-ray queries
//!   and 16-ray packets for coherent rays.
//! - [`intersect_triangle`]: the watertight ray/triangle test every accelerator uses, so all of
//!   them return exactly the distance a brute-force loop would.
//!
//! Closest-hit queries also come counting their work ([`Tally`], [`TraversalCounts`]): nodes
//! visited and primitives tested, for the `bvh-cost` heat map, at no cost to the plain queries.
//!
//! Every layout has a `validate()` that checks its invariants ([`ValidateError`]).
//! Node layouts are documented to the byte in [`bvh`], [`wide`] and [`tri4`], and together in
//! the crate's `README.md`, which also lists the algorithms, their papers and the tests.

#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod build;
pub mod bvh;
pub mod f32x4;
mod hugepage;
#[cfg(target_arch = "x86_64")]
mod kernel8;
#[cfg(target_arch = "x86_64")]
mod packet8;
#[cfg(target_arch = "x86_64")]
mod ray_lanes;
mod raybox;
pub mod sbvh;
pub mod tally;
#[cfg(test)]
mod test_rng;
pub mod tri4;
pub mod triangle;
pub mod triangle_bvh;
pub mod triangle_bvh8;
pub mod validate;
pub mod wide;
mod wide_sah;

pub use build::{BuildError, BuildParams, BuildQuality, MAX_PRIMITIVES, WideLeaves};
pub use bvh::{Bvh, BvhNode};
pub use f32x4::{F32x4, Mask4};
pub use tally::{Tally, TraversalCounts};
pub use tri4::Tri4;
pub use triangle::{TriangleHit, WatertightRay, intersect_triangle};
pub use triangle_bvh::{
    Hit, RayQuery, Triangle, TriangleBvh, brute_force_closest, gather_triangles,
};
pub use triangle_bvh8::{PACKET, TriangleBvh8};
pub use validate::ValidateError;
pub use wide::{Bvh8, Kernel, Node8};
