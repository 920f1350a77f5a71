//! A CSV read as columns: a run's or a sweep's.

use super::FigureError;
use std::path::Path;

/// A CSV read as columns of numbers (empty and text cells are NaN).
#[derive(Clone, Debug)]
pub struct Table {
    pub header: Vec<String>,
    pub columns: Vec<Vec<f64>>,
    /// A sweep's CSV (its header opens with `sweep,cases`), with its varied keys.
    pub sweep: Option<Vec<String>>,
}

/// Text columns of a sweep's CSV.
pub(super) const TEXT_COLUMNS: [&str; 4] = ["sweep", "shard", "status", "failure"];

impl Table {
    /// Reads `path`; errors name the file and line.
    pub fn read(path: &Path) -> Result<Table, FigureError> {
        let text = std::fs::read_to_string(path).map_err(|e| FigureError::Read {
            file: path.display().to_string(),
            error: e.to_string(),
        })?;
        Table::parse(&path.display().to_string(), &text)
    }

    pub fn parse(name: &str, text: &str) -> Result<Table, FigureError> {
        let mut lines = text.lines().enumerate();
        let header = loop {
            match lines.next() {
                Some((_, l)) if l.starts_with('#') => {}
                Some((_, l)) if l.trim().is_empty() => {}
                Some((_, l)) => {
                    break l
                        .split(',')
                        .map(|s| s.trim().to_string())
                        .collect::<Vec<_>>()
                }
                None => {
                    return Err(FigureError::NoHeader {
                        file: name.to_string(),
                    })
                }
            }
        };
        let text_column: Vec<bool> = header
            .iter()
            .map(|h| TEXT_COLUMNS.contains(&h.as_str()))
            .collect();
        let mut columns = vec![Vec::new(); header.len()];
        for (n, line) in lines {
            if line.trim().is_empty() || line.starts_with('#') {
                continue;
            }
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != header.len() {
                return Err(FigureError::Width {
                    file: name.to_string(),
                    line: n + 1,
                    cells: cells.len(),
                    header: header.len(),
                });
            }
            for (i, c) in cells.iter().enumerate() {
                let c = c.trim();
                let v = if c.is_empty() || text_column[i] {
                    f64::NAN
                } else {
                    c.parse::<f64>().map_err(|_| FigureError::NotANumber {
                        file: name.to_string(),
                        line: n + 1,
                        text: c.to_string(),
                        column: header[i].clone(),
                    })?
                };
                columns[i].push(v);
            }
        }
        if columns.first().is_none_or(|c| c.is_empty()) {
            return Err(FigureError::NoRows {
                file: name.to_string(),
            });
        }
        // A sweep's varied keys sit between `case` and `status`.
        let sweep = header
            .starts_with(&["sweep".into(), "cases".into()])
            .then(|| {
                let start = header.iter().position(|h| h == "case").map_or(0, |i| i + 1);
                let end = header.iter().position(|h| h == "status").unwrap_or(start);
                header[start.min(end)..end].to_vec()
            });
        Ok(Table {
            header,
            columns,
            sweep,
        })
    }

    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.header
            .iter()
            .position(|h| h == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// The columns `prefix0`, `prefix1`, ... that exist.
    pub(super) fn numbered(&self, prefix: &str) -> Vec<(String, &[f64])> {
        (0..)
            .map_while(|i| {
                let n = format!("{prefix}{i}");
                self.column(&n).map(|c| (n, c))
            })
            .collect()
    }
}
