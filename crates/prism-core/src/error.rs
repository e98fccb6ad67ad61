//! What a core refuses, and why.

use thiserror::Error;

/// Why a core refused a call. Each variant says which item was wrong and how.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A mesh's arrays do not describe triangles (`vertices.len() != 3 × triangles.len()`),
    /// or contain a NaN or infinity.
    #[error("mesh {mesh}: {reason}")]
    InvalidMesh {
        /// Index of the mesh.
        mesh: u32,
        /// What is wrong.
        reason: String,
    },
    /// `set_mesh` was given an index past the end (meshes are replaced or appended, never
    /// left with gaps).
    #[error("mesh index {index} is past the end (the core holds {count} meshes)")]
    MeshIndexOutOfRange {
        /// The index given.
        index: u32,
        /// How many meshes the core holds.
        count: u32,
    },
    /// An instance names a mesh the core does not hold, or has a non-invertible transform.
    #[error("instance {instance}: {reason}")]
    InvalidInstance {
        /// Index of the instance.
        instance: usize,
        /// What is wrong.
        reason: String,
    },
    /// An analytic shape has a non-finite or degenerate parameter.
    #[error("shape {shape}: {reason}")]
    InvalidShape {
        /// Index of the shape.
        shape: usize,
        /// What is wrong.
        reason: String,
    },
    /// A material parameter is outside its domain.
    #[error("material {material}: {reason}")]
    InvalidMaterial {
        /// Index of the material.
        material: usize,
        /// What is wrong.
        reason: String,
    },
    /// Geometry refers to a material the core was not given.
    #[error("{what} uses material {material}, but only {count} materials are set")]
    MaterialOutOfRange {
        /// The item that refers to it ("shape 3", "mesh 0 triangle 12").
        what: String,
        /// The material index used.
        material: u32,
        /// How many materials are set.
        count: u32,
    },
    /// A light has a non-finite or degenerate parameter.
    #[error("light {light}: {reason}")]
    InvalidLight {
        /// Index of the light.
        light: usize,
        /// What is wrong.
        reason: String,
    },
    /// A texture is too large, has the wrong number of texels or a non-finite texel, or a
    /// material refers to a texture the core was not given.
    #[error("texture{}: {reason}", texture.map(|t| format!(" {t}")).unwrap_or_default())]
    InvalidTexture {
        /// Index of the texture, where there is one.
        texture: Option<usize>,
        /// What is wrong.
        reason: String,
    },
    /// The camera view is degenerate.
    #[error("view: {0}")]
    InvalidView(String),
    /// Render settings or the frame buffer are outside what the core accepts.
    #[error("render settings: {0}")]
    InvalidSettings(String),
}
