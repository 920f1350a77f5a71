//! Parameter sweeps: many runs of one world with some fields varied, in parallel,
//! with results in a fixed order so that the output does not depend on threads.

use crate::sim::Summary;
use crate::world::{AnyScenario, World, WorldError};
use rayon::prelude::*;

/// How one world field varies.
#[derive(Clone, Debug, PartialEq)]
pub enum Vary {
    /// `KEY=a:b:n`: n evenly spaced values from a to b.
    Grid {
        key: String,
        from: f64,
        to: f64,
        count: usize,
    },
    /// `KEY=uniform:a:b`: drawn uniformly from [a, b] (with `--samples`).
    Uniform { key: String, from: f64, to: f64 },
    /// `KEY=normal:mean:sd`: drawn from a normal distribution (with `--samples`).
    Normal { key: String, mean: f64, sd: f64 },
}

impl Vary {
    pub fn key(&self) -> &str {
        match self {
            Vary::Grid { key, .. } | Vary::Uniform { key, .. } | Vary::Normal { key, .. } => key,
        }
    }
}

/// Parses `--vary` arguments.
pub fn parse_vary(s: &str) -> Result<Vary, String> {
    let (key, spec) = s.split_once('=').ok_or_else(|| {
        format!("--vary {s}: expected KEY=a:b:n, KEY=uniform:a:b or KEY=normal:mean:sd")
    })?;
    let key = key.trim().to_string();
    if key.is_empty() {
        return Err(format!("--vary {s}: the key is empty"));
    }
    let parts: Vec<&str> = spec.split(':').map(str::trim).collect();
    let num = |p: &str| {
        p.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("--vary {key}: `{p}` is not a finite number"))
    };
    match parts.as_slice() {
        ["uniform", a, b] => {
            let (from, to) = (num(a)?, num(b)?);
            if !(to > from) {
                return Err(format!("--vary {key}: the range {from}..{to} is empty"));
            }
            Ok(Vary::Uniform { key, from, to })
        }
        ["normal", m, sd] => {
            let (mean, sd) = (num(m)?, num(sd)?);
            if !(sd > 0.0) {
                return Err(format!(
                    "--vary {key}: the standard deviation must be positive (got {sd})"
                ));
            }
            Ok(Vary::Normal { key, mean, sd })
        }
        [a, b, n] => {
            let (from, to) = (num(a)?, num(b)?);
            let count: usize = n
                .parse()
                .map_err(|_| format!("--vary {key}: `{n}` is not a count of values"))?;
            if count == 0 {
                return Err(format!("--vary {key}: the grid is empty (0 values)"));
            }
            if count > 1 && from == to {
                return Err(format!("--vary {key}: the range {from}..{to} is empty"));
            }
            Ok(Vary::Grid {
                key,
                from,
                to,
                count,
            })
        }
        _ => Err(format!(
            "--vary {key}={spec}: expected a:b:n, uniform:a:b or normal:mean:sd"
        )),
    }
}

use crate::rng::SplitMix;

/// The cases: each a list of (key, value). Grids form their cartesian product; with
/// `samples`, random variables are drawn per case (grid variables then repeat).
pub fn cases(
    vary: &[Vary],
    samples: Option<usize>,
    seed: u64,
) -> Result<Vec<Vec<(String, f64)>>, String> {
    let grids: Vec<&Vary> = vary
        .iter()
        .filter(|v| matches!(v, Vary::Grid { .. }))
        .collect();
    let randoms: Vec<&Vary> = vary
        .iter()
        .filter(|v| !matches!(v, Vary::Grid { .. }))
        .collect();
    if !randoms.is_empty() && samples.is_none() {
        return Err(format!(
            "--vary {}: random ranges need --samples N",
            randoms[0].key()
        ));
    }
    let mut out: Vec<Vec<(String, f64)>> = vec![Vec::new()];
    for g in grids {
        if let Vary::Grid {
            key,
            from,
            to,
            count,
        } = g
        {
            let mut next = Vec::with_capacity(out.len() * count);
            for base in &out {
                for i in 0..*count {
                    let v = if *count == 1 {
                        *from
                    } else {
                        from + (to - from) * i as f64 / (*count - 1) as f64
                    };
                    let mut c = base.clone();
                    c.push((key.clone(), v));
                    next.push(c);
                }
            }
            out = next;
        }
    }
    if let Some(n) = samples {
        if n == 0 {
            return Err("--samples: must be at least 1".into());
        }
        let mut rng = SplitMix::new(seed);
        let mut next = Vec::with_capacity(out.len() * n);
        for base in &out {
            for _ in 0..n {
                let mut c = base.clone();
                for r in &randoms {
                    let v = match r {
                        Vary::Uniform { from, to, .. } => from + (to - from) * rng.unit(),
                        Vary::Normal { mean, sd, .. } => mean + sd * rng.normal(),
                        Vary::Grid { .. } => unreachable!(),
                    };
                    c.push((r.key().to_string(), v));
                }
                next.push(c);
            }
        }
        out = next;
    }
    if out.len() > 1_000_000 {
        return Err(format!("{} cases is more than a sweep runs", out.len()));
    }
    Ok(out)
}

/// Loads and builds every case before anything runs, so that a bad value stops the
/// sweep with its key named.
pub fn prepare(
    load: impl Fn(&[(String, String)]) -> Result<World, WorldError>,
    base_set: &[(String, String)],
    cases: &[Vec<(String, f64)>],
) -> Result<Vec<AnyScenario>, String> {
    cases
        .iter()
        .map(|case| {
            let mut set = base_set.to_vec();
            // Whole numbers go in as integers, so that integer fields (sim.delay,
            // sim.substeps) take them; float fields accept integers too.
            set.extend(case.iter().map(|(k, v)| {
                (
                    k.clone(),
                    if v.fract() == 0.0 && v.abs() < 1e15 {
                        format!("{}", *v as i64)
                    } else {
                        format!("{v:?}")
                    },
                )
            }));
            let shown = case
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(", ");
            load(&set)
                .and_then(|w| w.build())
                .map_err(|e| format!("the case {shown} is rejected:\n{e}"))
        })
        .collect()
}

/// A case's outcome: its summary (also when the run failed, with the error), and
/// its traced path when asked for.
pub struct Outcome {
    pub result: Result<Summary, (String, Summary)>,
    pub traced: Vec<[f32; 3]>,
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
    let summary = m.summary(start.elapsed().as_secs_f64());
    Outcome {
        result: r
            .map(|_| summary.clone())
            .map_err(|e| (e.to_string(), summary)),
        traced: t.points,
    }
}

/// Runs every case on the current rayon pool; results come back in case order.
/// With `trace_every`, each case's path is kept (every n-th step).
pub fn run_all(
    scenarios: &[AnyScenario],
    trace_every: Option<u64>,
    on_done: &(dyn Fn() + Sync),
) -> Vec<Outcome> {
    scenarios
        .par_iter()
        .map(|s| {
            let out = match s {
                AnyScenario::Jib(s) => run_one(s, trace_every),
                AnyScenario::Scooter(s) => run_one(s, trace_every),
                AnyScenario::Unicycle(s) => run_one(s, trace_every),
            };
            on_done();
            out
        })
        .collect()
}

/// The metric columns of a sweep, in order: all deterministic (no wall time).
pub const METRICS: &[&str] = &[
    "status",
    "final_error",
    "settling_pathlength",
    "rms_distance_after_settling",
    "max_distance_after_settling",
    "max_planar_distance_after_settling",
    "max_steering_rate",
    "steering_rate_used",
    "max_disagreement",
    "max_slip",
    "rms_slip",
    "skids",
    "switches",
    "max_penetration",
];

pub fn metric_values(r: &Result<Summary, (String, Summary)>) -> Vec<String> {
    let (status, s) = match r {
        Ok(s) => ("ok", s),
        Err((_, s)) => ("failed", s),
    };
    let o = |v: Option<f64>| v.map(|x| format!("{x}")).unwrap_or_default();
    vec![
        status.to_string(),
        format!("{}", s.final_error),
        o(s.settling_pathlength),
        o(s.rms_distance_after_settling),
        o(s.max_distance_after_settling),
        o(s.max_planar_distance_after_settling),
        format!("{}", s.max_steering_rate),
        o(s.steering_rate_used),
        format!("{}", s.max_disagreement),
        format!("{}", s.max_slip),
        format!("{}", s.rms_slip),
        format!("{}", s.skids),
        format!("{}", s.switches),
        format!("{}", s.max_penetration),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_form_a_product_and_samples_are_seeded() {
        let v = vec![
            parse_vary("a=0:1:3").unwrap(),
            parse_vary("b=1:2:2").unwrap(),
        ];
        let c = cases(&v, None, 0).unwrap();
        assert_eq!(c.len(), 6);
        assert_eq!(c[5], vec![("a".to_string(), 1.0), ("b".to_string(), 2.0)]);
        let r = vec![
            parse_vary("x=uniform:0:1").unwrap(),
            parse_vary("y=normal:0:2").unwrap(),
        ];
        let a = cases(&r, Some(200), 7).unwrap();
        assert_eq!(a, cases(&r, Some(200), 7).unwrap());
        assert_ne!(a, cases(&r, Some(200), 8).unwrap());
        assert!(a.iter().all(|c| (0.0..1.0).contains(&c[0].1)));
        let mean = a.iter().map(|c| c[1].1).sum::<f64>() / 200.0;
        let var = a.iter().map(|c| (c[1].1 - mean).powi(2)).sum::<f64>() / 199.0;
        assert!(
            mean.abs() < 0.5 && (var.sqrt() - 2.0).abs() < 0.4,
            "mean {mean} sd {}",
            var.sqrt()
        );
    }

    #[test]
    fn bad_vary_arguments_name_the_key() {
        for (arg, needle) in [
            ("k=1:2:0", "empty"),
            ("k=1:1:3", "empty"),
            ("k=uniform:2:1", "empty"),
            ("k=normal:0:-1", "positive"),
            ("k=a:b:3", "finite"),
            ("=1:2:3", "key"),
            ("k", "expected"),
        ] {
            let e = parse_vary(arg).unwrap_err();
            assert!(e.contains(needle), "{arg}: {e}");
        }
    }
}
