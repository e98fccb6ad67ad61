//! Prism's scene model ([`Scene`]) and the loaders that fill it from files.
//!
//! A loader turns a file into a `Scene` plus a [`LoadReport`] of warnings, or into a
//! [`SceneError`] that names the file, the line where known, and what is wrong.

pub mod error;
pub mod scene;

pub use error::{LoadReport, SceneError};
pub use scene::{Mesh, Scene};
