//! Why a scene could not be loaded, and what was loaded with reservations.

use std::path::PathBuf;
use thiserror::Error;

/// A scene that could not be loaded. Displays as `FILE:LINE:COLUMN: message` (line and
/// column when known), the form editors and terminals link to.
#[derive(Debug, Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file was read but is not a valid scene.
    #[error("{}{}: {message}", path.display(), location(*line, *column))]
    Invalid {
        /// The file (or a name such as `<built-in>`).
        path: PathBuf,
        /// 1-based line, where known.
        line: Option<usize>,
        /// 1-based column, where known.
        column: Option<usize>,
        /// What is wrong, in words a user can act on.
        message: String,
    },
}

fn location(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(":{l}:{c}"),
        (Some(l), None) => format!(":{l}"),
        _ => String::new(),
    }
}

/// What a loader wants the user to know about a scene it did load: ignored properties,
/// defaults it filled in, approximations it made.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LoadReport {
    /// One sentence each.
    pub warnings: Vec<String>,
    /// The cameras the file defines, in the order `--camera N` counts them (name and
    /// kind); empty for formats without cameras.
    pub cameras: Vec<String>,
    /// Which of `cameras` the scene uses; `None` when the loader made one up.
    pub camera_used: Option<usize>,
    /// The file had no (usable) camera: the scene's camera frames its bounds.
    pub camera_generated: bool,
    /// The file had no lights: the scene has the documented default light.
    pub default_light: bool,
}
