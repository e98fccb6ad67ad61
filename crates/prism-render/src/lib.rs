//! Prism's render system: it owns a [`Scene`], pushes it through the [`RenderCore`](prism_core::RenderCore) door,
//! and turns frame buffers into image files. It never touches a core's internals.

pub mod compare;
pub mod input;
pub mod output;
pub mod render_system;

pub use input::{InputError, LinearImage, read_linear_image};
pub use output::{ImageFormat, OutputError, image_format_for, write_file_atomically, write_image};
pub use prism_scene::Scene;
pub use render_system::{RenderSystem, mesh_to_core};
