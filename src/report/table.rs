//! Plain-text tables with aligned columns, and the same data as CSV.

use super::write::write_text;
use crate::MrvisError;
use std::path::Path;

/// A table of strings with a header row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    headers: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column headers and no rows.
    pub fn new<S: Into<String>>(headers: impl IntoIterator<Item = S>) -> Table {
        Table {
            headers: headers.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row.
    ///
    /// # Errors
    /// [`MrvisError::BadParameter`] when the row does not have one cell per
    /// column.
    pub fn push_row<S: Into<String>>(
        &mut self,
        row: impl IntoIterator<Item = S>,
    ) -> Result<(), MrvisError> {
        let row: Vec<String> = row.into_iter().map(Into::into).collect();
        if row.len() != self.headers.len() {
            return Err(MrvisError::BadParameter {
                name: "table row",
                reason: format!("expected {} cells, found {}", self.headers.len(), row.len()),
            });
        }
        self.rows.push(row);
        Ok(())
    }

    /// The column headers.
    #[must_use]
    pub fn headers(&self) -> &[String] {
        &self.headers
    }

    /// The rows.
    #[must_use]
    pub fn rows(&self) -> &[Vec<String>] {
        &self.rows
    }

    /// Renders the table with aligned columns: numeric columns right-aligned,
    /// text columns left-aligned, a dashed rule under the header.
    #[must_use]
    pub fn render(&self) -> String {
        let n = self.headers.len();
        let mut width: Vec<usize> = self.headers.iter().map(|h| h.chars().count()).collect();
        let mut numeric = vec![true; n];
        for row in &self.rows {
            for (c, cell) in row.iter().enumerate() {
                width[c] = width[c].max(cell.chars().count());
                if !looks_numeric(cell) {
                    numeric[c] = false;
                }
            }
        }
        let line = |cells: &[String]| -> String {
            let parts: Vec<String> = cells
                .iter()
                .enumerate()
                .map(|(c, s)| {
                    if numeric[c] {
                        format!("{s:>w$}", w = width[c])
                    } else {
                        format!("{s:<w$}", w = width[c])
                    }
                })
                .collect();
            parts.join("  ").trim_end().to_string()
        };
        let mut out = line(&self.headers);
        out.push('\n');
        let rule: Vec<String> = width.iter().map(|&w| "-".repeat(w)).collect();
        out.push_str(&rule.join("  "));
        out.push('\n');
        for row in &self.rows {
            out.push_str(&line(row));
            out.push('\n');
        }
        out
    }

    /// The table as CSV (RFC 4180: fields with a comma, quote or line break
    /// are quoted, quotes doubled; lines end with `\n`).
    #[must_use]
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        for row in std::iter::once(&self.headers).chain(&self.rows) {
            let fields: Vec<String> = row.iter().map(|f| csv_field(f)).collect();
            out.push_str(&fields.join(","));
            out.push('\n');
        }
        out
    }

    /// Writes [`Table::to_csv`] to `path` atomically.
    ///
    /// # Errors
    /// [`MrvisError::Storage`] wrapping the I/O error, which names the path.
    pub fn write_csv(&self, path: &Path) -> Result<(), MrvisError> {
        write_text(path, &self.to_csv())
    }
}

fn looks_numeric(s: &str) -> bool {
    let t = s.trim().trim_end_matches(['×', '%', 'x']);
    !t.is_empty() && (t.parse::<f64>().is_ok() || t == "-" || t == "inf")
}

fn csv_field(f: &str) -> String {
    if f.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", f.replace('"', "\"\""))
    } else {
        f.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_align_and_numbers_right_align() {
        let mut t = Table::new(["backend", "bytes"]);
        t.push_row(["dense", "1234"]).unwrap();
        t.push_row(["haar-long-name", "5"]).unwrap();
        let s = t.render();
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[0].starts_with("backend         bytes"), "{s}");
        assert!(lines[2].ends_with(" 1234"), "{s}");
        assert!(lines[3].ends_with("    5"), "{s}");
        assert_eq!(lines[2].len(), lines[3].len());
    }

    #[test]
    fn wrong_row_length_is_an_error() {
        let mut t = Table::new(["a", "b"]);
        let e = t.push_row(["1"]).unwrap_err().to_string();
        assert!(e.contains("expected 2 cells, found 1"), "{e}");
    }

    #[test]
    fn csv_quotes_when_needed() {
        let mut t = Table::new(["name", "params"]);
        t.push_row(["haar", "slack=0.01, k=3"]).unwrap();
        t.push_row(["say \"hi\"", "x"]).unwrap();
        assert_eq!(
            t.to_csv(),
            "name,params\nhaar,\"slack=0.01, k=3\"\n\"say \"\"hi\"\"\",x\n"
        );
    }

    #[test]
    fn csv_file_round_trips() {
        let dir = std::env::temp_dir().join(format!("mrvis-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.csv");
        let mut t = Table::new(["eps", "bound"]);
        t.push_row(["0.1", "0.05"]).unwrap();
        t.write_csv(&p).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "eps,bound\n0.1,0.05\n"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
