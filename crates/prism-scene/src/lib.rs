//! Prism's scene model ([`Scene`]) and the loaders that fill it from files.
//!
//! A loader turns a file into a `Scene` plus a [`LoadReport`] of warnings, or into a
//! [`SceneError`] that names the file, the line where known, and what is wrong.
//! [`load`] picks the loader by file extension; [`parse_toml`] reads Prism's native format
//! (`docs/scene-format.md`); [`builtin_default`] is the classic Whitted scene.

pub mod error;
mod load;
pub mod scene;
mod source_map;
mod toml_format;
mod toml_loader;

pub use error::{LoadReport, SceneError};
pub use load::{MAX_SCENE_FILE_BYTES, SUPPORTED_EXTENSIONS, builtin_default, load};
pub use scene::{Mesh, Scene};
pub use toml_loader::parse_toml;
