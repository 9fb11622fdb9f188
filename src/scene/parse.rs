//! The scene text format.
//!
//! ```text
//! # a comment line; blank lines are allowed
//! x0 y0 x1 y1          # one occluder per line, fields separated by white space
//! x0 y0 x1 y1 0        # optional fifth field: transmittance, only 0 (opaque) for now
//! ```
//!
//! - Everything from `#` to the end of a line is a comment.
//! - Numbers are decimal floating-point as accepted by Rust's `f64::from_str`
//!   (`1`, `-0.5`, `2.5e-3`); `nan` and `inf` are rejected as non-finite.
//! - A transmittance other than 0 is rejected ("translucent occluders are not
//!   supported yet"); one outside `[0, 1]` is rejected as invalid.
//! - Errors name the file, the 1-based line and what is wrong, quoting the
//!   offending field ([`MrvisError::SceneSyntax`]); line 0 means the whole file.
//! - A file without any occluder is an error (an empty scene).
//! - Limits, checked before memory is committed: at most
//!   [`MAX_SCENE_BYTES`] bytes (1 GiB) and [`MAX_OCCLUDERS`] occluders.
//!
//! [`write_scene_text`] prints every coordinate with Rust's shortest
//! round-trip formatting, so parse(write(scene)) == scene bit for bit.

use std::fmt::Write as _;
use std::path::Path;

use super::Scene;
use crate::{DVec2, MrvisError, Segment};

/// Largest scene file accepted, in bytes (1 GiB).
pub const MAX_SCENE_BYTES: u64 = 1 << 30;

/// Largest number of occluders accepted in one scene (2^25 ≈ 33.5 million,
/// about 1 GiB of segments).
pub const MAX_OCCLUDERS: usize = 1 << 25;

fn syntax(path: &Path, line: usize, reason: String) -> MrvisError {
    MrvisError::SceneSyntax {
        path: path.to_path_buf(),
        line,
        reason,
    }
}

const FIELD_NAMES: [&str; 5] = ["x0", "y0", "x1", "y1", "transmittance"];

fn number(path: &Path, line: usize, k: usize, field: &str) -> Result<f64, MrvisError> {
    let v: f64 = field.parse().map_err(|_| {
        syntax(
            path,
            line,
            format!(
                "field {} ({}) is not a number: \"{}\"",
                k + 1,
                FIELD_NAMES[k],
                field.escape_debug()
            ),
        )
    })?;
    if !v.is_finite() {
        return Err(syntax(
            path,
            line,
            format!(
                "field {} ({}) is not finite: \"{}\"",
                k + 1,
                FIELD_NAMES[k],
                field.escape_debug()
            ),
        ));
    }
    Ok(v)
}

/// Parses one line (without its newline); `Ok(None)` for blank and comment lines.
///
/// # Errors
/// [`MrvisError::SceneSyntax`] naming `path`, `line` and the problem.
pub fn parse_line(text: &str, path: &Path, line: usize) -> Result<Option<Segment>, MrvisError> {
    let content = match text.find('#') {
        Some(i) => &text[..i],
        None => text,
    };
    let fields: Vec<&str> = content.split_whitespace().take(6).collect();
    if fields.is_empty() {
        return Ok(None);
    }
    if fields.len() != 4 && fields.len() != 5 {
        let found = if fields.len() > 5 {
            "more than 5".to_string()
        } else {
            fields.len().to_string()
        };
        return Err(syntax(
            path,
            line,
            format!(
                "expected 4 fields `x0 y0 x1 y1` (and an optional transmittance), found {found}"
            ),
        ));
    }
    let mut v = [0.0; 4];
    for (k, slot) in v.iter_mut().enumerate() {
        *slot = number(path, line, k, fields[k])?;
    }
    if let Some(t) = fields.get(4) {
        let t = number(path, line, 4, t)?;
        if !(0.0..=1.0).contains(&t) {
            return Err(syntax(
                path,
                line,
                format!("transmittance must be in [0, 1], found {t}"),
            ));
        }
        if t != 0.0 {
            return Err(syntax(
                path,
                line,
                format!(
                    "translucent occluders are not supported yet (transmittance {t}; only 0 is accepted)"
                ),
            ));
        }
    }
    let (a, b) = (DVec2::new(v[0], v[1]), DVec2::new(v[2], v[3]));
    if a == b {
        return Err(syntax(
            path,
            line,
            format!("zero-length segment: both ends are ({}, {})", v[0], v[1]),
        ));
    }
    Ok(Some(Segment::new(a, b)))
}

/// Parses a whole scene text; `path` only names the source in errors.
///
/// # Errors
/// [`MrvisError::SceneSyntax`] for the first bad line, for more than
/// [`MAX_OCCLUDERS`] occluders, or for a scene without occluders (line 0).
pub fn parse_scene(text: &str, path: &Path) -> Result<Scene, MrvisError> {
    let mut occluders = Vec::new();
    for (i, l) in text.lines().enumerate() {
        if let Some(s) = parse_line(l, path, i + 1)? {
            if occluders.len() == MAX_OCCLUDERS {
                return Err(syntax(
                    path,
                    i + 1,
                    format!("more than {MAX_OCCLUDERS} occluders (the limit)"),
                ));
            }
            occluders.push(s);
        }
    }
    if occluders.is_empty() {
        return Err(syntax(
            path,
            0,
            "empty scene: no occluder line `x0 y0 x1 y1` found".into(),
        ));
    }
    Ok(Scene { occluders })
}

/// The text form of a scene, with a header comment; exact round trip through
/// [`parse_scene`] (shortest round-trip `f64` formatting).
#[must_use]
pub fn write_scene_text(scene: &Scene, header: &[String]) -> String {
    let mut out = String::with_capacity(64 * scene.occluders.len() + 64);
    out.push_str("# mrvis scene: one opaque occluder per line, x0 y0 x1 y1\n");
    for h in header {
        for l in h.lines() {
            let _ = writeln!(out, "# {l}");
        }
    }
    let _ = writeln!(out, "# occluders: {}", scene.occluders.len());
    for s in &scene.occluders {
        let _ = writeln!(out, "{:?} {:?} {:?} {:?}", s.a.x, s.a.y, s.b.x, s.b.y);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.scene")
    }

    #[test]
    fn comments_blank_lines_and_fifth_column() {
        let s = parse_scene("# c\n\n0 0 1 1 # trailing\n  1 2 3 4 0\n", p()).unwrap();
        assert_eq!(s.occluders.len(), 2);
        assert_eq!(s.occluders[1].b, DVec2::new(3.0, 4.0));
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_scene("0 0 1 1\n0 0 x 1\n", p())
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.scene:2:") && e.contains("\"x\""), "{e}");
        let e = parse_scene("0 0 1\n", p()).unwrap_err().to_string();
        assert!(e.contains(":1:") && e.contains("found 3"), "{e}");
        let e = parse_scene("0 0 1 1 0.5\n", p()).unwrap_err().to_string();
        assert!(
            e.contains("translucent occluders are not supported yet"),
            "{e}"
        );
        let e = parse_scene("0 0 nan 1\n", p()).unwrap_err().to_string();
        assert!(e.contains("not finite"), "{e}");
        let e = parse_scene("1 1 1 1\n", p()).unwrap_err().to_string();
        assert!(e.contains("zero-length"), "{e}");
        let e = parse_scene("# nothing\n", p()).unwrap_err().to_string();
        assert!(e.contains("empty scene"), "{e}");
    }

    #[test]
    fn exact_round_trip() {
        let s = Scene {
            occluders: vec![Segment::new(
                DVec2::new(0.1, -1e-300),
                DVec2::new(1.0 / 3.0, 12345678.901234567),
            )],
        };
        let back = parse_scene(&write_scene_text(&s, &["hi".into()]), p()).unwrap();
        assert_eq!(back, s);
    }
}
