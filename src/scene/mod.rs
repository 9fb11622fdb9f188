//! Scenes of opaque occluder segments: the text format ([`parse`]), loading
//! and atomic writing, and seeded generators ([`generate`]).

use serde::{Deserialize, Serialize};
use std::io::Read as _;
use std::path::Path;

use crate::{MrvisError, Segment};

pub mod generate;
pub mod parse;
pub mod rng;

/// A scene: opaque occluder segments (transmittance 0, the paper's case).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The occluders.
    pub occluders: Vec<Segment>,
}

/// Reads and parses a scene file (format in [`parse`]).
///
/// The size is checked against [`parse::MAX_SCENE_BYTES`] before the file is
/// read, and the read itself is capped, so a huge or growing file cannot
/// exhaust memory. Lines that are not valid UTF-8 are errors naming the line.
///
/// # Errors
/// [`MrvisError::Io`] if the file cannot be opened or read;
/// [`MrvisError::SceneSyntax`] for a file above the size limit (line 0), a bad
/// line, too many occluders or an empty scene.
pub fn load_scene(path: &Path) -> Result<Scene, MrvisError> {
    let io = |source| MrvisError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let too_big = |size: u64| MrvisError::SceneSyntax {
        path: path.to_path_buf(),
        line: 0,
        reason: format!(
            "file is {size} bytes, above the limit of {} bytes (1 GiB)",
            parse::MAX_SCENE_BYTES
        ),
    };
    let len = file.metadata().map_err(io)?.len();
    if len > parse::MAX_SCENE_BYTES {
        return Err(too_big(len));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(parse::MAX_SCENE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > parse::MAX_SCENE_BYTES {
        return Err(too_big(bytes.len() as u64));
    }
    parse_bytes(&bytes, path)
}

/// Parses scene bytes line by line (`\n` or `\r\n` line ends), reporting a
/// line that is not UTF-8 by its number.
///
/// # Errors
/// As [`parse::parse_scene`], plus invalid UTF-8.
pub fn parse_bytes(bytes: &[u8], path: &Path) -> Result<Scene, MrvisError> {
    match std::str::from_utf8(bytes) {
        Ok(text) => parse::parse_scene(text, path),
        Err(e) => {
            let line = 1 + bytes[..e.valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            Err(MrvisError::SceneSyntax {
                path: path.to_path_buf(),
                line,
                reason: format!(
                    "not valid UTF-8 text (byte {} of the file)",
                    e.valid_up_to()
                ),
            })
        }
    }
}

/// Writes `scene` to `path` atomically in the text format (exact round trip).
///
/// # Errors
/// [`MrvisError::Storage`] (I/O, naming the path) if the write fails.
pub fn write_scene(path: &Path, scene: &Scene) -> Result<(), MrvisError> {
    write_scene_with_header(path, scene, &[])
}

/// As [`write_scene`], with extra `# ` comment lines at the top (for example
/// the generator and its parameters).
///
/// # Errors
/// [`MrvisError::Storage`] if the write fails.
pub fn write_scene_with_header(
    path: &Path,
    scene: &Scene,
    header: &[String],
) -> Result<(), MrvisError> {
    let text = parse::write_scene_text(scene, header);
    mrvis_storage::write_atomic(path, text.as_bytes())?;
    Ok(())
}
