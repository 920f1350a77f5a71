//! The sweep's CSV: a header, then one row per case in case order. Every row
//! opens with the sweep's identity, so that a file copied without its companions
//! still says where it comes from: the sweep's fingerprint (`sweep`), its case
//! count (`cases`) and, in a shard's file, the shard (`shard`, `K/N`). [`merge`]
//! puts shards back together into exactly the file one machine writes.
//!
//! ```text
//! sweep,cases,case,model.rho,status,final_error,...            (one machine)
//! 3f2a9c1e00112233,1200,0,0.9,ok,1.2e-5,...
//! sweep,cases,shard,case,model.rho,status,final_error,...      (shard 2 of 8)
//! 3f2a9c1e00112233,1200,2/8,2,0.91,ok,1.1e-5,...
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
    Metric {
        name: "energy_residual",
        cell: |o| summary_cell(o, |s| optional(s.energy_residual)),
    },
    // Real obstacles and a payload, for studies of what the cobot meets and
    // carries (0 where a world has neither).
    Metric {
        name: "contacts",
        cell: |o| summary_cell(o, |s| s.contacts.to_string()),
    },
    Metric {
        name: "max_contact_force",
        cell: |o| summary_cell(o, |s| number(s.max_contact_force)),
    },
    Metric {
        name: "max_payload_swing",
        cell: |o| summary_cell(o, |s| number(s.max_payload_swing)),
    },
    Metric {
        name: "max_payload_slide",
        cell: |o| summary_cell(o, |s| number(s.max_payload_slide)),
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

/// The cells that open every row: the sweep's fingerprint, its case count and,
/// in a shard's file, the shard.
pub fn identity(sweep: &Sweep, shard: Option<super::Shard>) -> Vec<String> {
    let mut cells = vec![
        format!("{:016x}", sweep.hash),
        sweep.design.len().to_string(),
    ];
    if let Some(s) = shard {
        cells.push(format!("{}/{}", s.index, s.count));
    }
    cells
}

/// The header line.
pub fn columns(sweep: &Sweep, shard: Option<super::Shard>) -> String {
    let identity: &[&str] = if shard.is_some() {
        &["sweep", "cases", "shard"]
    } else {
        &["sweep", "cases"]
    };
    identity
        .iter()
        .copied()
        .chain(std::iter::once("case"))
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

/// A case's whole row: the identity, the case, its values and its metrics.
pub fn row(identity: &[String], index: u64, values: &[f64], o: &Outcome) -> Vec<String> {
    identity
        .iter()
        .cloned()
        .chain(std::iter::once(index.to_string()))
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

/// A shard's file being read: where it is, its lines, the number of the line
/// last read, and its first row (read ahead for the shard's identity).
struct ShardFile {
    path: PathBuf,
    lines: std::io::Lines<std::io::BufReader<std::fs::File>>,
    line: u64,
    first: Option<String>,
}

/// The identity a shard's row opens with.
#[derive(PartialEq)]
struct Identity {
    hash: String,
    cases: u64,
    shard: (u64, u64),
}

/// The identity cells of a shard's row (`sweep,cases,shard,...`).
fn parse_identity(row: &str) -> Option<Identity> {
    let mut cells = row.splitn(4, ',');
    let hash = cells.next()?.to_string();
    let cases = cells.next()?.parse().ok()?;
    let (k, n) = cells.next()?.split_once('/')?;
    Some(Identity {
        hash,
        cases,
        shard: (k.parse().ok()?, n.parse().ok()?),
    })
}

/// The identity columns a shard's header opens with.
const SHARD_HEADER: &str = "sweep,cases,shard,case,";

/// Merges shard files into `out`, checking that they come from one sweep (the
/// same fingerprint, case count, shard count and columns), that every shard
/// holding cases is there once, and that each holds exactly its cases in order.
/// Streams: memory does not grow with the case count. `out` is written as
/// `out.partial` and renamed when complete; it is the file one machine writes
/// (the rows without their `shard` cell).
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
    // Shards by index (the count is a file's word: no list of that length).
    let mut slots: std::collections::BTreeMap<u64, ShardFile> = Default::default();
    let mut empty: Vec<(PathBuf, String)> = Vec::new();
    for path in inputs {
        let read = |e: std::io::Error| err(format!("{}: cannot read: {e}", path.display()));
        let file = std::fs::File::open(path).map_err(read)?;
        let mut lines = std::io::BufReader::new(file).lines();
        let header = match lines.next() {
            Some(l) => l.map_err(read)?,
            None => {
                return Err(err(format!(
                    "{}: is empty; is it a sweep CSV?",
                    path.display()
                )))
            }
        };
        if !header.starts_with(SHARD_HEADER) {
            let what = if header.starts_with("sweep,cases,case,") {
                "is a whole sweep, not a shard (it has no `shard` column)".to_string()
            } else {
                format!("`{header}` is not a shard's header (`{SHARD_HEADER}...`)")
            };
            return Err(err(format!("{}:1: {what}", path.display())));
        }
        // A shard of more shards than cases may hold none: it adds nothing.
        let Some(row) = lines.next().transpose().map_err(read)? else {
            empty.push((path.clone(), header));
            continue;
        };
        let id = parse_identity(&row).ok_or_else(|| {
            err(format!(
                "{}:2: `{row}` does not open with a sweep's identity (`HASH,CASES,K/N,case`)",
                path.display()
            ))
        })?;
        let (k, n) = id.shard;
        match &first {
            None => {
                if n == 0 || k >= n {
                    return Err(err(format!(
                        "{}:2: shard {k}/{n} is out of range",
                        path.display()
                    )));
                }
            }
            Some((f, fheader, fpath)) => {
                let differs = if f.hash != id.hash {
                    Some(format!("sweep {} against {}", id.hash, f.hash))
                } else if f.cases != id.cases {
                    Some(format!("{} cases against {}", id.cases, f.cases))
                } else if f.shard.1 != n {
                    Some(format!("{n} shards against {}", f.shard.1))
                } else if *fheader != header {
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
                if k >= n {
                    return Err(err(format!(
                        "{}:2: shard {k}/{n} is out of range",
                        path.display()
                    )));
                }
            }
        }
        if let Some(other) = slots.get(&k) {
            return Err(err(format!(
                "shard {k}/{n} is given twice ({} and {})",
                other.path.display(),
                path.display()
            )));
        }
        slots.insert(
            k,
            ShardFile {
                path: path.clone(),
                lines,
                line: 1,
                first: Some(row),
            },
        );
        if first.is_none() {
            first = Some((id, header, path.clone()));
        }
    }
    let Some((id, header, first_path)) = first else {
        return Err(err(format!(
            "no shard holds a case ({} empty)",
            empty
                .iter()
                .map(|(p, _)| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    };
    // A shard with no rows says only its columns: they must be the sweep's.
    if let Some((p, _)) = empty.iter().find(|(_, h)| *h != header) {
        return Err(err(format!(
            "{}: comes from another sweep than {} (other columns); shards merge only with the same world, overrides and cases",
            p.display(),
            first_path.display()
        )));
    }
    let n = id.shard.1;
    // Shard k holds cases k, k + n, ...: one past the case count holds none.
    let missing: Vec<String> = (0..n.min(id.cases))
        .filter(|k| !slots.contains_key(k))
        .take(8)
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
    let whole_header = header.replacen(",shard,", ",", 1);
    let mut shards = slots;
    (|| -> Result<(), MergeError> {
        let (file, mut w) = PartialFile::create(out)
            .map_err(|e| err(format!("{}: cannot write: {e}", out.display())))?;
        let io = |e: std::io::Error| err(format!("{}: cannot write: {e}", out.display()));
        let fail = |m: String| {
            let _ = std::fs::remove_file(&file.partial);
            err(m)
        };
        writeln!(w, "{whole_header}").map_err(io)?;
        for i in 0..id.cases {
            let k = i % n;
            let s = shards.get_mut(&k).expect("checked above");
            s.line += 1;
            let l = match s.first.take().map(Ok).or_else(|| s.lines.next()) {
                Some(Ok(l)) => l,
                Some(Err(e)) => {
                    return Err(fail(format!("{}: cannot read: {e}", s.path.display())))
                }
                None => {
                    return Err(fail(format!(
                        "{}:{}: ends before case {i}: the shard is incomplete",
                        s.path.display(),
                        s.line
                    )))
                }
            };
            let mut cells = l.splitn(5, ',');
            let (hash, cases, shard, case) =
                (cells.next(), cells.next(), cells.next(), cells.next());
            let want_shard = format!("{k}/{n}");
            if hash != Some(id.hash.as_str())
                || cases != Some(id.cases.to_string().as_str())
                || shard != Some(want_shard.as_str())
            {
                return Err(fail(format!(
                    "{}:{}: the row is not of sweep {}, {} cases, shard {want_shard}",
                    s.path.display(),
                    s.line,
                    id.hash,
                    id.cases
                )));
            }
            let case = case.unwrap_or("");
            if case != i.to_string() {
                return Err(fail(format!(
                    "{}:{}: expected case {i}, found `{case}`: rows are missing, repeated or out of order",
                    s.path.display(),
                    s.line
                )));
            }
            let rest = cells.next().map(|r| format!(",{r}")).unwrap_or_default();
            writeln!(w, "{},{},{case}{rest}", id.hash, id.cases).map_err(io)?;
        }
        for s in shards.values_mut() {
            if let Some(l) = s.first.take().map(Ok).or_else(|| s.lines.next()) {
                let l = l.unwrap_or_default();
                return Err(fail(format!(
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
