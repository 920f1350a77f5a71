//! The sweep's CSV: one row per case, in case order, under a first line that
//! identifies the sweep. A shard's file is the same with its share of the rows and
//! the shard named in that line; [`merge`] puts shards back together into exactly
//! the file one machine writes.
//!
//! ```text
//! # cobot sweep 3f2a...: 1200 cases          (# ... , shard 2/8 in a shard's file)
//! case,model.rho,status,final_error,...
//! 0,0.9,ok,1.2e-5,...
//! ```

use super::{Outcome, Status, Sweep};
use crate::sim::PartialFile;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// A metric column of the sweep's table: its name and how a case fills it.
#[derive(Clone, Copy)]
pub struct Metric {
    pub name: &'static str,
    cell: fn(&Outcome) -> String,
}

/// A cell from the case's summary; empty for a rejected case, which has none.
fn summary_cell(o: &Outcome, cell: impl Fn(&crate::sim::Summary) -> String) -> String {
    o.summary.as_ref().map(cell).unwrap_or_default()
}

/// A cell that may be absent (a case that never settles): empty then.
fn optional(v: Option<f64>) -> String {
    v.map(number).unwrap_or_default()
}

/// The metric columns, after `case` and the varied keys: all deterministic (no
/// wall time). `failure` is the failure's kind (`singular`, `diverged`, `plant`,
/// `rejected`, ...), empty when the case ran to its end. The header and every
/// row are read from this one list.
pub const METRICS: &[Metric] = &[
    Metric {
        name: "status",
        cell: |o| {
            match o.status {
                Status::Ok => "ok",
                Status::Failed { .. } => "failed",
                Status::Rejected { .. } => "rejected",
            }
            .into()
        },
    },
    Metric {
        name: "final_error",
        cell: |o| summary_cell(o, |s| number(s.final_error)),
    },
    Metric {
        name: "settling_pathlength",
        cell: |o| summary_cell(o, |s| optional(s.settling_pathlength)),
    },
    Metric {
        name: "rms_distance_after_settling",
        cell: |o| summary_cell(o, |s| optional(s.rms_distance_after_settling)),
    },
    Metric {
        name: "max_distance_after_settling",
        cell: |o| summary_cell(o, |s| optional(s.max_distance_after_settling)),
    },
    Metric {
        name: "max_planar_distance_after_settling",
        cell: |o| summary_cell(o, |s| optional(s.max_planar_distance_after_settling)),
    },
    Metric {
        name: "max_steering_rate",
        cell: |o| summary_cell(o, |s| number(s.max_steering_rate)),
    },
    Metric {
        name: "steering_rate_used",
        cell: |o| summary_cell(o, |s| optional(s.steering_rate_used)),
    },
    Metric {
        name: "max_disagreement",
        cell: |o| summary_cell(o, |s| number(s.max_disagreement)),
    },
    Metric {
        name: "max_slip",
        cell: |o| summary_cell(o, |s| number(s.max_slip)),
    },
    Metric {
        name: "rms_slip",
        cell: |o| summary_cell(o, |s| number(s.rms_slip)),
    },
    Metric {
        name: "skids",
        cell: |o| summary_cell(o, |s| s.skids.to_string()),
    },
    Metric {
        name: "switches",
        cell: |o| summary_cell(o, |s| s.switches.to_string()),
    },
    Metric {
        name: "max_penetration",
        cell: |o| summary_cell(o, |s| number(s.max_penetration)),
    },
    Metric {
        name: "min_clearance",
        cell: |o| summary_cell(o, |s| optional(s.min_clearance)),
    },
    Metric {
        name: "min_passivity_margin",
        cell: |o| summary_cell(o, |s| number(s.min_passivity_margin)),
    },
    // A person who reacts: what the run cost them (empty for other operators).
    Metric {
        name: "task_time",
        cell: |o| summary_cell(o, |s| optional(s.person.as_ref().and_then(|p| p.task_time))),
    },
    Metric {
        name: "human_work",
        cell: |o| summary_cell(o, |s| optional(s.person.as_ref().map(|p| p.work))),
    },
    Metric {
        name: "force_integral",
        cell: |o| summary_cell(o, |s| optional(s.person.as_ref().map(|p| p.force_integral))),
    },
    Metric {
        name: "peak_force",
        cell: |o| summary_cell(o, |s| optional(s.person.as_ref().map(|p| p.peak_force))),
    },
    Metric {
        name: "mean_cross_force",
        cell: |o| {
            summary_cell(o, |s| {
                optional(s.person.as_ref().map(|p| p.mean_cross_force))
            })
        },
    },
    Metric {
        name: "rms_path_error",
        cell: |o| summary_cell(o, |s| optional(s.person.as_ref().map(|p| p.rms_path_error))),
    },
    Metric {
        name: "failure",
        cell: |o| {
            match &o.status {
                Status::Ok => "",
                Status::Failed { kind, .. } => kind,
                Status::Rejected { .. } => "rejected",
            }
            .into()
        },
    },
];

/// The first line: the sweep's fingerprint and case count, and the shard.
pub fn identity(sweep: &Sweep, shard: Option<super::Shard>) -> String {
    let mut line = format!(
        "# cobot sweep {:016x}: {} cases",
        sweep.hash,
        sweep.design.len()
    );
    if let Some(s) = shard {
        line.push_str(&format!(", shard {}/{}", s.index, s.count));
    }
    line
}

/// The column line.
pub fn columns(sweep: &Sweep) -> String {
    std::iter::once("case")
        .chain(sweep.design.keys())
        .chain(METRICS.iter().map(|m| m.name))
        .collect::<Vec<_>>()
        .join(",")
}

/// A case's cells after `case` and its values.
pub fn metric_values(o: &Outcome) -> Vec<String> {
    METRICS.iter().map(|m| (m.cell)(o)).collect()
}

/// A number in its shortest form that reads back exactly, with an exponent when
/// very small or large (`1e-157`, not 157 zeros).
pub fn number(x: f64) -> String {
    format!("{x:?}")
}

/// A case's whole row.
pub fn row(index: u64, values: &[f64], o: &Outcome) -> Vec<String> {
    std::iter::once(index.to_string())
        .chain(values.iter().map(|v| number(*v)))
        .chain(metric_values(o))
        .collect()
}

/// Why shards do not merge; every message names the file (and line).
#[derive(Debug)]
pub struct MergeError(pub String);

impl std::fmt::Display for MergeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

struct ShardFile {
    path: PathBuf,
    lines: std::io::Lines<std::io::BufReader<std::fs::File>>,
    line: u64,
}

struct Identity {
    hash: String,
    cases: u64,
    shard: Option<(u64, u64)>,
}

fn parse_identity(line: &str) -> Option<Identity> {
    let rest = line.strip_prefix("# cobot sweep ")?;
    let (hash, rest) = rest.split_once(": ")?;
    let (cases, shard) = match rest.split_once(", shard ") {
        Some((c, s)) => {
            let (k, n) = s.split_once('/')?;
            (c, Some((k.parse().ok()?, n.parse().ok()?)))
        }
        None => (rest, None),
    };
    Some(Identity {
        hash: hash.to_string(),
        cases: cases.strip_suffix(" cases")?.parse().ok()?,
        shard,
    })
}

/// Merges shard files into `out`, checking that they come from one sweep (same
/// fingerprint, case count and columns), that every shard is there once, and that
/// each holds exactly its cases in order. Streams: memory does not grow with the
/// case count. `out` is written as `out.partial` and renamed when complete.
pub fn merge(out: &Path, inputs: &[PathBuf]) -> Result<(), MergeError> {
    let err = |m: String| MergeError(m);
    if inputs.is_empty() {
        return Err(err("cobot merge: no shard files given".into()));
    }
    for i in inputs {
        if same_file(i, out) {
            return Err(err(format!(
                "cobot merge: the output {} is also an input",
                out.display()
            )));
        }
    }
    let mut first: Option<(Identity, String, PathBuf)> = None;
    let mut slots: Vec<Option<ShardFile>> = Vec::new();
    for path in inputs {
        let file = std::fs::File::open(path)
            .map_err(|e| err(format!("{}: cannot read: {e}", path.display())))?;
        let mut lines = std::io::BufReader::new(file).lines();
        let mut next = |what: &str| -> Result<String, MergeError> {
            match lines.next() {
                Some(Ok(l)) => Ok(l),
                Some(Err(e)) => Err(err(format!("{}: cannot read: {e}", path.display()))),
                None => Err(err(format!(
                    "{}: ends before its {what} line; is it a sweep CSV?",
                    path.display()
                ))),
            }
        };
        let id_line = next("first")?;
        let id = parse_identity(&id_line).ok_or_else(|| {
            err(format!(
                "{}:1: `{id_line}` is not a sweep's first line (`# cobot sweep HASH: N cases, shard K/N`)",
                path.display()
            ))
        })?;
        let cols = next("column")?;
        let Some((k, n)) = id.shard else {
            return Err(err(format!(
                "{}:1: is a whole sweep, not a shard (no `shard K/N`)",
                path.display()
            )));
        };
        match &first {
            None => {
                slots = (0..n).map(|_| None).collect();
                first = Some((id, cols, path.clone()));
            }
            Some((f, fcols, fpath)) => {
                let differs = if f.hash != id.hash {
                    Some(format!("sweep {} against {}", id.hash, f.hash))
                } else if f.cases != id.cases {
                    Some(format!("{} cases against {}", id.cases, f.cases))
                } else if f.shard.map(|s| s.1) != Some(n) {
                    Some(format!(
                        "{n} shards against {}",
                        f.shard.map(|s| s.1).unwrap_or(0)
                    ))
                } else if *fcols != cols {
                    Some("other columns".to_string())
                } else {
                    None
                };
                if let Some(d) = differs {
                    return Err(err(format!(
                        "{}: comes from another sweep than {} ({d}); shards merge only with the same world, overrides and cases",
                        path.display(),
                        fpath.display()
                    )));
                }
            }
        }
        if k >= n {
            return Err(err(format!(
                "{}:1: shard {k}/{n} is out of range",
                path.display()
            )));
        }
        if let Some(other) = &slots[k as usize] {
            return Err(err(format!(
                "shard {k}/{n} is given twice ({} and {})",
                other.path.display(),
                path.display()
            )));
        }
        slots[k as usize] = Some(ShardFile {
            path: path.clone(),
            lines,
            line: 2,
        });
    }
    let (id, cols, _) = first.expect("at least one input");
    let n = slots.len() as u64;
    let missing: Vec<String> = (0..n)
        .filter(|k| slots[*k as usize].is_none())
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        let (noun, verb) = if missing.len() > 1 {
            ("shards", "are")
        } else {
            ("shard", "is")
        };
        return Err(err(format!(
            "{noun} {} {verb} missing: all {n} shards of the sweep are needed",
            missing.join(", ")
        )));
    }
    let mut shards: Vec<ShardFile> = slots.into_iter().map(|s| s.expect("checked")).collect();
    (|| -> Result<(), MergeError> {
        let (file, mut w) = PartialFile::create(out)
            .map_err(|e| err(format!("{}: cannot write: {e}", out.display())))?;
        let io = |e: std::io::Error| err(format!("{}: cannot write: {e}", out.display()));
        writeln!(w, "# cobot sweep {}: {} cases", id.hash, id.cases).map_err(io)?;
        writeln!(w, "{cols}").map_err(io)?;
        for i in 0..id.cases {
            let s = &mut shards[(i % n) as usize];
            s.line += 1;
            let l = match s.lines.next() {
                Some(Ok(l)) => l,
                Some(Err(e)) => return Err(err(format!("{}: cannot read: {e}", s.path.display()))),
                None => {
                    let _ = std::fs::remove_file(&file.partial);
                    return Err(err(format!(
                        "{}:{}: ends before case {i}: the shard is incomplete",
                        s.path.display(),
                        s.line
                    )));
                }
            };
            let case = l.split(',').next().unwrap_or("");
            if case != i.to_string() {
                let _ = std::fs::remove_file(&file.partial);
                return Err(err(format!(
                    "{}:{}: expected case {i}, found `{case}`: rows are missing, repeated or out of order",
                    s.path.display(),
                    s.line
                )));
            }
            writeln!(w, "{l}").map_err(io)?;
        }
        for s in &mut shards {
            if let Some(l) = s.lines.next() {
                let _ = std::fs::remove_file(&file.partial);
                let l = l.unwrap_or_default();
                return Err(err(format!(
                    "{}:{}: a row past the sweep's last case: `{l}`",
                    s.path.display(),
                    s.line + 1
                )));
            }
        }
        file.commit(w).map_err(io)
    })()
}

/// Whether two paths name one file (also when one does not exist yet).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => {
            let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
            abs(a) == abs(b)
        }
    }
}
