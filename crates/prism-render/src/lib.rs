//! Prism's render system: it owns a [`Scene`], pushes it through the [`RenderCore`] door,
//! and turns frame buffers into image files. It never touches a core's internals.

pub mod render_system;

pub use prism_scene::Scene;
pub use render_system::{RenderSystem, mesh_to_core};
