//! Prism's scene model ([`Scene`]) and the loaders that fill it from files.
//!
//! A loader turns a file into a `Scene` plus a [`LoadReport`] of warnings, or into a
//! [`SceneError`] that names the file, the line where known, and what is wrong.
//! [`load()`] picks the loader by file extension; [`parse_toml`] reads Prism's native format
//! (`docs/scene-format.md`); [`builtin_default`] is the classic Whitted scene.

pub mod error;
pub mod framing;
mod gltf_animation;
mod gltf_audit;
mod gltf_loader;
pub mod image_texture;
mod load;
pub mod mesh_scene;
pub mod motion_keys;
mod obj_loader;
mod ply_loader;
pub mod scene;
mod source_map;
mod toml_format;
mod toml_loader;

pub use error::{LoadReport, SceneError};
pub use gltf_loader::SUPPORTED_EXTENSIONS as GLTF_EXTENSIONS;
pub use load::{
    LoadOptions, MAX_SCENE_FILE_BYTES, SUPPORTED_EXTENSIONS, builtin_default, load, load_with,
};
pub use scene::{Mesh, Scene};
pub use toml_loader::parse_toml;
