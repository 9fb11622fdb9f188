//! Pair files for the batch modes (`mrvis eval --pairs`, `mrvis exact
//! --pairs`): one query per line, `x0,y0,x1,y1 x0,y0,x1,y1` (S1 then S2),
//! blank lines and `#` comments allowed.
//!
//! The file is read one line at a time and each pair is handed on as soon
//! as it is read, so the answers to the pairs before a bad line are already
//! out when the bad line stops the run; the error names the file and the
//! line. A line longer than [`MAX_LINE_BYTES`] is an error, so a file with
//! no line breaks cannot grow memory without bound.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use mrvis::{MrvisError, Segment};

use super::common::{check_pair, parse_segment};

/// The longest line accepted (a pair needs about 200 bytes at full precision).
pub const MAX_LINE_BYTES: u64 = 64 * 1024;

/// One pair of a pair file, with its 1-based line number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumberedPair {
    /// The line it was read from.
    pub line: usize,
    /// The emitter S1.
    pub s1: Segment,
    /// The receiver S2.
    pub s2: Segment,
}

fn syntax(path: &Path, line: usize, reason: String) -> MrvisError {
    MrvisError::SceneSyntax {
        path: path.to_path_buf(),
        line,
        reason,
    }
}

/// The pair on one line, `None` for a blank or comment line.
///
/// # Errors
/// [`MrvisError::SceneSyntax`] naming `path` and `line`: not two segments,
/// a bad number, a degenerate segment, or a pair the form factor refuses
/// (as `--s1`/`--s2` would be refused).
pub fn parse_pair_line(
    text: &str,
    path: &Path,
    line: usize,
) -> Result<Option<NumberedPair>, MrvisError> {
    let body = text.split('#').next().unwrap_or("").trim();
    if body.is_empty() {
        return Ok(None);
    }
    let fields: Vec<&str> = body.split_whitespace().collect();
    if fields.len() != 2 {
        return Err(syntax(
            path,
            line,
            format!(
                "expected two segments `x0,y0,x1,y1 x0,y0,x1,y1` (S1 then S2), found {} field(s)",
                fields.len()
            ),
        ));
    }
    let segment = |k: usize, name: &str| {
        parse_segment(fields[k]).map_err(|e| syntax(path, line, format!("{name}: {e}")))
    };
    let (s1, s2) = (segment(0, "S1")?, segment(1, "S2")?);
    check_pair(&s1, &s2).map_err(|e| syntax(path, line, e.to_string()))?;
    Ok(Some(NumberedPair { line, s1, s2 }))
}

/// Calls `answer` for every pair of `reader`, in file order, and stops at
/// the first bad line or the first error of `answer`.
///
/// # Errors
/// The first bad line ([`parse_pair_line`]), a line over
/// [`MAX_LINE_BYTES`], text that is not UTF-8, a read error (naming
/// `path`), or the first error `answer` returns.
pub fn for_each_pair<R: Read>(
    reader: R,
    path: &Path,
    mut answer: impl FnMut(NumberedPair) -> Result<(), MrvisError>,
) -> Result<(), MrvisError> {
    let mut reader = BufReader::new(reader);
    let mut buf = Vec::new();
    for line in 1.. {
        buf.clear();
        let n = (&mut reader)
            .take(MAX_LINE_BYTES + 1)
            .read_until(b'\n', &mut buf)
            .map_err(|source| MrvisError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        if n == 0 {
            return Ok(());
        }
        if n as u64 > MAX_LINE_BYTES {
            return Err(syntax(
                path,
                line,
                format!("line longer than {MAX_LINE_BYTES} bytes"),
            ));
        }
        let text = std::str::from_utf8(&buf)
            .map_err(|_| syntax(path, line, "the line is not UTF-8 text".into()))?;
        if let Some(pair) = parse_pair_line(text, path, line)? {
            answer(pair)?;
        }
    }
    Ok(())
}

/// Opens `path` and runs [`for_each_pair`] on it.
///
/// # Errors
/// As [`for_each_pair`]; a file that cannot be opened is an I/O error
/// naming it.
pub fn for_each_pair_in_file(
    path: &Path,
    answer: impl FnMut(NumberedPair) -> Result<(), MrvisError>,
) -> Result<(), MrvisError> {
    let file = std::fs::File::open(path).map_err(|source| MrvisError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    for_each_pair(file, path, answer)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> (Vec<NumberedPair>, Result<(), MrvisError>) {
        let mut got = Vec::new();
        let r = for_each_pair(text.as_bytes(), Path::new("pairs.txt"), |p| {
            got.push(p);
            Ok(())
        });
        (got, r)
    }

    #[test]
    fn comments_and_blank_lines_are_skipped_and_lines_numbered() {
        let (got, r) =
            read("# ground to sky\n\n-1,0,1,0 -1,3,1,3\n  0,0,1,0\t0,2,1,2  # tail comment\n");
        r.unwrap();
        assert_eq!(got.len(), 2);
        assert_eq!((got[0].line, got[1].line), (3, 4));
        assert_eq!(got[0].s1.a.x, -1.0);
        assert_eq!(got[1].s2.b.y, 2.0);
    }

    #[test]
    fn a_bad_line_is_named_and_the_pairs_before_it_are_kept() {
        for (bad, says) in [
            ("0,0,1,0", "two segments"),
            ("0,0,1,0 0,2,1,2 0,3,1,3", "two segments"),
            ("0,0,1,0 0,2,x,2", "S2"),
            ("0,0,0,0 0,2,1,2", "S1"),
            ("0,0,1e200,0 0,2,1,2", "exceeds"),
            ("0,0,1,0 0,2,1,nan", "S2"),
        ] {
            let text = format!("0,0,1,0 0,2,1,2\n\n{bad}\n0,0,1,0 0,3,1,3\n");
            let (got, r) = read(&text);
            assert_eq!(got.len(), 1, "{bad}");
            let e = r.unwrap_err().to_string();
            assert!(e.starts_with("pairs.txt:3:"), "{bad}: {e}");
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn an_endless_line_is_refused_without_reading_it_all() {
        let long = "1".repeat(MAX_LINE_BYTES as usize + 10);
        let (got, r) = read(&format!("0,0,1,0 0,2,1,2\n{long}"));
        assert_eq!(got.len(), 1);
        assert!(
            r.unwrap_err()
                .to_string()
                .contains("pairs.txt:2: line longer")
        );
    }

    #[test]
    fn bytes_that_are_not_text_are_an_error_naming_the_line() {
        let mut bytes = b"0,0,1,0 0,2,1,2\n".to_vec();
        bytes.extend_from_slice(&[0xff, 0xfe, b'\n']);
        let mut n = 0;
        let r = for_each_pair(&bytes[..], Path::new("p"), |_| {
            n += 1;
            Ok(())
        });
        assert_eq!(n, 1);
        assert!(r.unwrap_err().to_string().starts_with("p:2:"));
    }

    #[test]
    fn an_error_of_the_answer_stops_the_run() {
        let mut n = 0;
        let r = for_each_pair(
            "0,0,1,0 0,2,1,2\n0,0,1,0 0,3,1,3\n".as_bytes(),
            Path::new("p"),
            |_| {
                n += 1;
                Err(MrvisError::Validation("stop".into()))
            },
        );
        assert_eq!(n, 1);
        assert!(r.is_err());
    }
}
