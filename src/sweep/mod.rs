//! Parameter sweeps: many runs of one world with some fields varied.
//!
//! The case list is a function of the case index ([`design`]), so a sweep can run
//! any share of it (a shard, one case) on any machine. Cases run on worker threads
//! and their rows leave in case order through a bounded reorder buffer, so that
//! the output does not depend on threads and memory does not grow with the case
//! count. [`table`] is the CSV those rows make, and how shards merge into it.

pub mod design;
pub mod table;

pub use design::{parse_vary, set_value, Design, Sampling, Vary};

use crate::sim::Summary;
use crate::world::{AnyScenario, World};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Condvar, Mutex};

/// One sweep: the world as loaded (its text is read once), the overrides of every
/// case, and the case list.
pub struct Sweep {
    pub world: World,
    pub base_set: Vec<(String, String)>,
    pub design: Design,
    /// Identifies the sweep in every file it writes: the world's text, the
    /// overrides, the case list and the program's version.
    pub hash: u64,
}

/// Which cases a run takes: case `i` belongs to shard `i % count`. Interleaving
/// spreads the expensive corners of a grid over the shards.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// The number of this shard's cases out of `cases`.
    pub fn len(&self, cases: u64) -> u64 {
        (cases + self.count - 1 - self.index) / self.count
    }

    /// The case index of this shard's `j`-th case.
    pub fn case(&self, j: u64) -> u64 {
        self.index + j * self.count
    }
}

/// Parses `--shard K/N` (K counted from 0, as job-array indices are).
pub fn parse_shard(s: &str) -> Result<Shard, String> {
    let bad = || format!("--shard {s}: expected K/N with 0 <= K < N (e.g. 0/4)");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let index: u64 = k.trim().parse().map_err(|_| bad())?;
    let count: u64 = n.trim().parse().map_err(|_| bad())?;
    if count == 0 || index >= count {
        return Err(bad());
    }
    Ok(Shard { index, count })
}

/// What receives each case's outcome, in case order: its index, its values, the outcome.
pub type OnCase<'a> = dyn FnMut(u64, &[f64], Outcome) -> std::io::Result<()> + 'a;

/// How a case ended.
#[derive(Clone, Debug)]
pub enum Status {
    Ok,
    /// The run failed: its kind (`RunError::kind`) and message.
    Failed {
        kind: &'static str,
        message: String,
    },
    /// The case's world was refused (a drawn value outside its field's rule).
    Rejected {
        message: String,
    },
}

/// A case's outcome: how it ended, its summary (also when the run failed: what it
/// reached), and its traced path when asked for.
pub struct Outcome {
    pub status: Status,
    pub summary: Option<Summary>,
    pub traced: Vec<[f32; 3]>,
}

impl Sweep {
    /// Loads the world once with the common overrides, and checks the probe cases
    /// ([`Design::probes`]) so that a bad range stops the sweep before it starts.
    pub fn new(
        world: &str,
        base_set: Vec<(String, String)>,
        design: Design,
    ) -> Result<Sweep, String> {
        let loaded = crate::world::load(world, &base_set).map_err(|e| e.to_string())?;
        loaded.build().map_err(|e| e.to_string())?;
        let mut text = format!("cobot {}\n{}\n", env!("CARGO_PKG_VERSION"), loaded.text);
        for (k, v) in &base_set {
            text.push_str(&format!("--set {k}={v}\n"));
        }
        text.push_str(&design.canonical());
        let sweep = Sweep {
            hash: fnv1a(text.as_bytes()),
            world: loaded,
            base_set,
            design,
        };
        for probe in sweep.design.probes() {
            if let Err(e) = sweep.scenario(&probe) {
                return Err(format!(
                    "the case {} is rejected:\n{e}",
                    sweep.describe(&probe)
                ));
            }
        }
        Ok(sweep)
    }

    /// Every override of a case: the common ones, then the case's values.
    pub fn case_set(&self, values: &[f64]) -> Vec<(String, String)> {
        let mut set = self.base_set.clone();
        set.extend(self.design.case_set(values));
        set
    }

    /// `k=v, k=v` of a case's values.
    pub fn describe(&self, values: &[f64]) -> String {
        self.design
            .keys()
            .zip(values)
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    pub fn scenario(&self, values: &[f64]) -> Result<AnyScenario, String> {
        // Untraced: a rejected case names the key; tracing which override
        // caused it would check the world again per override, per case.
        World::checked(
            &self.world.file,
            &self.world.text,
            &self.case_set(values),
            false,
        )
        .and_then(|w| w.build())
        .map_err(|e| {
            // A varied key's value came from --vary, not --set.
            let mut msg = e.to_string();
            for k in self.design.keys() {
                msg = msg.replace(&format!("by --set {k})"), &format!("by --vary {k})"));
            }
            msg
        })
    }

    /// The `cobot run` command that replays a case.
    pub fn command_line(&self, world: &str, values: &[f64]) -> String {
        let mut line = format!("cobot run {}", shell_word(world));
        for (k, v) in self.case_set(values) {
            line.push_str(" --set ");
            line.push_str(&shell_word(&format!("{k}={v}")));
        }
        line
    }

    /// Runs one case.
    pub fn run_case(&self, values: &[f64], trace_every: Option<u64>) -> Outcome {
        match self.scenario(values) {
            Ok(scenario) => crate::each_scenario!(scenario, s => run_one(&s, trace_every)),
            Err(message) => Outcome {
                status: Status::Rejected { message },
                summary: None,
                traced: Vec::new(),
            },
        }
    }

    /// Runs a shard's cases on `threads` workers and hands each outcome to
    /// `on_case` in case order. At most a window of outcomes waits for an earlier
    /// case, so memory is flat in the case count. An error from `on_case` stops the
    /// workers and is returned.
    pub fn run(
        &self,
        shard: Shard,
        threads: usize,
        trace_every: Option<u64>,
        on_case: &mut OnCase<'_>,
        progress: &(dyn Fn() + Sync),
    ) -> std::io::Result<()> {
        let case = |values: &[f64]| self.run_case(values, trace_every);
        self.run_cases(shard, threads, &case, on_case, progress)
    }

    /// [`Sweep::run`] with a user's law giving every step's command (a law
    /// made afresh for each case by `law`): a fixture, controller or person of
    /// the user's, over the sweep's cases. A case whose world is another
    /// cobot's is rejected.
    pub fn run_law<A: crate::plant::Physical<N, C>, const N: usize, const C: usize>(
        &self,
        shard: Shard,
        threads: usize,
        law: &(dyn Fn() -> Box<dyn crate::sim::Law<N, C>> + Sync),
        on_case: &mut OnCase<'_>,
        progress: &(dyn Fn() + Sync),
    ) -> std::io::Result<()> {
        let case = |values: &[f64]| match self.scenario(values) {
            Ok(any) => match any.into_typed::<A, N, C>() {
                Some(s) => run_law_one(s, law().as_mut()),
                None => Outcome {
                    status: Status::Rejected {
                        message: format!("the law is for a {}, not this world's cobot", A::NAME),
                    },
                    summary: None,
                    traced: Vec::new(),
                },
            },
            Err(message) => Outcome {
                status: Status::Rejected { message },
                summary: None,
                traced: Vec::new(),
            },
        };
        self.run_cases(shard, threads, &case, on_case, progress)
    }

    fn run_cases(
        &self,
        shard: Shard,
        threads: usize,
        case: &(dyn Fn(&[f64]) -> Outcome + Sync),
        on_case: &mut OnCase<'_>,
        progress: &(dyn Fn() + Sync),
    ) -> std::io::Result<()> {
        let threads = threads.max(1);
        let total = shard.len(self.design.len());
        let window = 16 * threads as u64;
        let next = &AtomicU64::new(0);
        let stop = &AtomicBool::new(false);
        let written = &(Mutex::new(0u64), Condvar::new());
        let (tx, rx) = mpsc::channel::<(u64, Vec<f64>, Outcome)>();
        std::thread::scope(|scope| {
            for _ in 0..threads {
                let tx = tx.clone();
                scope.spawn(move || loop {
                    let j = next.fetch_add(1, Ordering::SeqCst);
                    if j >= total || stop.load(Ordering::SeqCst) {
                        break;
                    }
                    {
                        // The worker holding the earliest unwritten case never waits.
                        let (lock, cv) = written;
                        let mut w = lock.lock().unwrap_or_else(|e| e.into_inner());
                        while j >= *w + window && !stop.load(Ordering::SeqCst) {
                            w = cv.wait(w).unwrap_or_else(|e| e.into_inner());
                        }
                    }
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let values = self.design.case(shard.case(j));
                    let outcome = case(&values);
                    progress();
                    if tx.send((j, values, outcome)).is_err() {
                        break;
                    }
                });
            }
            drop(tx);
            let mut pending = BTreeMap::new();
            let mut done = 0u64;
            let mut result = Ok(());
            for (j, values, outcome) in rx {
                pending.insert(j, (values, outcome));
                while let Some((values, outcome)) = pending.remove(&done) {
                    if result.is_ok() {
                        result = on_case(shard.case(done), &values, outcome);
                        if result.is_err() {
                            stop.store(true, Ordering::SeqCst);
                        }
                    }
                    done += 1;
                }
                let (lock, cv) = written;
                *lock.lock().unwrap_or_else(|e| e.into_inner()) = done;
                cv.notify_all();
            }
            result
        })
    }
}

/// FNV-1a, 64 bits: a stable fingerprint (not a security hash).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// A word as a POSIX shell reads it back unchanged.
fn shell_word(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:+,@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// Keeps every n-th configuration, for drawing.
struct Trace<const N: usize> {
    every: u64,
    points: Vec<[f32; 3]>,
}

impl<const N: usize, const C: usize> crate::sim::Sink<N, C> for Trace<N> {
    fn row(&mut self, r: &crate::sim::StepRow<N, C>) -> std::io::Result<()> {
        if r.step.is_multiple_of(self.every) {
            let c = &r.config;
            self.points.push([
                c[0] as f32,
                c[1] as f32,
                if N >= 3 { c[2] as f32 } else { 0.0 },
            ]);
        }
        Ok(())
    }
}

fn run_one<A: crate::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &crate::world::Scenario<A, N, C>,
    trace_every: Option<u64>,
) -> Outcome {
    let start = std::time::Instant::now();
    let mut m = crate::sim::Metrics::new(s.metrics);
    let mut t = Trace::<N> {
        every: trace_every.unwrap_or(u64::MAX).max(1),
        points: Vec::new(),
    };
    let r = {
        let mut sinks: Vec<&mut dyn crate::sim::Sink<N, C>> = vec![&mut m];
        if trace_every.is_some() {
            sinks.push(&mut t);
        }
        s.run(&s.settings, &mut crate::sim::Fanout(sinks), None)
    };
    Outcome {
        status: match r {
            Ok(_) => Status::Ok,
            Err(e) => Status::Failed {
                kind: e.kind(),
                message: e.to_string(),
            },
        },
        summary: Some(m.summary(start.elapsed().as_secs_f64())),
        traced: t.points,
    }
}

fn run_law_one<A: crate::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: crate::world::Scenario<A, N, C>,
    law: &mut dyn crate::sim::Law<N, C>,
) -> Outcome {
    let start = std::time::Instant::now();
    let mut m = crate::sim::Metrics::new(s.metrics);
    let r = crate::sim::Simulation::new(std::sync::Arc::new(s)).run_with(law, &mut m, None);
    let status = match r {
        Ok(()) => Status::Ok,
        Err(crate::sim::StepError::Run(e)) => Status::Failed {
            kind: e.kind(),
            message: e.to_string(),
        },
        Err(e) => Status::Failed {
            kind: "command",
            message: e.to_string(),
        },
    };
    Outcome {
        status,
        summary: Some(m.summary(start.elapsed().as_secs_f64())),
        traced: Vec::new(),
    }
}

/// A whole sweep in memory, as `cobot sweep --csv` writes it: the header's
/// columns and each case's cells, in case order. `vary` holds `--vary` values
/// (`KEY=a:b:n`, ...); `design` is "random" or "lhs".
pub fn cells(
    world: &str,
    set: Vec<(String, String)>,
    vary: &[String],
    samples: Option<u64>,
    seed: u64,
    design: &str,
    threads: usize,
) -> Result<(Vec<String>, Vec<Vec<String>>), String> {
    let sampling = match design {
        "random" => Sampling::Random,
        "lhs" => Sampling::Lhs,
        _ => {
            return Err(format!(
                "design: {design:?}, expected \"random\" or \"lhs\""
            ))
        }
    };
    let vary = vary
        .iter()
        .map(|v| parse_vary(v))
        .collect::<Result<Vec<_>, _>>()?;
    let design = Design::new(vary, samples, seed, sampling)?;
    let sweep = Sweep::new(world, set, design)?;
    let identity = table::identity(&sweep, None);
    let header = table::columns(&sweep, None)
        .split(',')
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    sweep
        .run(
            Shard::ALL,
            threads,
            None,
            &mut |i, values, o| {
                rows.push(table::row(&identity, i, values, &o));
                Ok(())
            },
            &|| {},
        )
        .map_err(|e| e.to_string())?;
    Ok((header, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_cases_and_parse_strictly() {
        let mut seen = 0u64;
        let mut hit = vec![0u32; 103];
        for k in 0..4 {
            let s = parse_shard(&format!("{k}/4")).unwrap();
            for j in 0..s.len(103) {
                hit[s.case(j) as usize] += 1;
                seen += 1;
            }
        }
        assert_eq!(seen, 103);
        assert!(hit.iter().all(|h| *h == 1), "{hit:?}");
        assert_eq!(Shard { index: 3, count: 4 }.len(3), 0);
        for bad in ["4/4", "1/0", "1", "a/2", "-1/2"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn shell_words_read_back_unchanged() {
        assert_eq!(shell_word("model.rho=0.95"), "model.rho=0.95");
        assert_eq!(
            shell_word("path.point=[0.0, -1.0]"),
            "'path.point=[0.0, -1.0]'"
        );
        assert_eq!(
            shell_word("sim.plant=\"physics\""),
            "'sim.plant=\"physics\"'"
        );
        assert_eq!(shell_word("it's"), "'it'\\''s'");
    }
}
