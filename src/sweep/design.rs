//! The case list of a sweep, as a function of the case index: any case can be made
//! alone (for a shard, or to replay it) without making the ones before it, and
//! nothing proportional to the case count is ever held.
//!
//! Order: the grid-like variables (`a:b:n`, `log:a:b:n`, `[a, b, c]`) form a
//! cartesian product in the order they are given, the first varying slowest; with
//! `--samples S`, each grid point has `S` random cases after it. Case `i` is grid
//! point `i / S`, sample `i % S`.

use crate::rng::SplitMix;

/// The most cases one sweep describes: a study beyond this is several sweeps.
pub const MAX_CASES: u64 = 1_000_000_000;
/// The most samples a Latin hypercube holds its strata for (4 bytes each).
pub const MAX_LHS_SAMPLES: u64 = 10_000_000;
/// The most values one list holds.
const MAX_LIST: usize = 10_000;

/// How one world field varies.
#[derive(Clone, Debug, PartialEq)]
pub enum Vary {
    /// `KEY=a:b:n`: n evenly spaced values from a to b.
    Grid {
        key: String,
        from: f64,
        to: f64,
        count: u64,
    },
    /// `KEY=log:a:b:n`: n values from a to b evenly spaced in log (a, b > 0).
    Log {
        key: String,
        from: f64,
        to: f64,
        count: u64,
    },
    /// `KEY=[a, b, c]`: the values given.
    List { key: String, values: Vec<f64> },
    /// `KEY=uniform:a:b`: drawn uniformly from [a, b) (with `--samples`).
    Uniform { key: String, from: f64, to: f64 },
    /// `KEY=normal:mean:sd`: drawn from a normal distribution (with `--samples`).
    Normal { key: String, mean: f64, sd: f64 },
}

impl Vary {
    pub fn key(&self) -> &str {
        match self {
            Vary::Grid { key, .. }
            | Vary::Log { key, .. }
            | Vary::List { key, .. }
            | Vary::Uniform { key, .. }
            | Vary::Normal { key, .. } => key,
        }
    }

    /// The number of values of a grid-like variable; `None` for a random one.
    pub fn values(&self) -> Option<u64> {
        match self {
            Vary::Grid { count, .. } | Vary::Log { count, .. } => Some(*count),
            Vary::List { values, .. } => Some(values.len() as u64),
            Vary::Uniform { .. } | Vary::Normal { .. } => None,
        }
    }

    /// Value `i` of a grid-like variable.
    pub fn value(&self, i: u64) -> f64 {
        let frac = |count: u64| {
            if count <= 1 {
                0.0
            } else {
                i as f64 / (count - 1) as f64
            }
        };
        match self {
            Vary::Grid {
                from, to, count, ..
            } => {
                // The last value is `to` exactly, not `from + (to - from) * 1`.
                if i + 1 == *count && *count > 1 {
                    *to
                } else {
                    from + (to - from) * frac(*count)
                }
            }
            Vary::Log {
                from, to, count, ..
            } => {
                if i + 1 == *count && *count > 1 {
                    *to
                } else {
                    from * (to / from).powf(frac(*count))
                }
            }
            Vary::List { values, .. } => values[i as usize],
            Vary::Uniform { .. } | Vary::Normal { .. } => f64::NAN,
        }
    }

    /// The value of a random variable at the quantile `u` in [0, 1).
    fn at_quantile(&self, u: f64) -> f64 {
        match self {
            Vary::Uniform { from, to, .. } => from + (to - from) * u,
            Vary::Normal { mean, sd, .. } => mean + sd * normal_quantile(u.max(f64::MIN_POSITIVE)),
            _ => f64::NAN,
        }
    }
}

/// Parses `--vary` arguments.
pub fn parse_vary(s: &str) -> Result<Vary, String> {
    let (key, spec) = s.split_once('=').ok_or_else(|| {
        format!(
            "--vary {s}: expected KEY=a:b:n, KEY=log:a:b:n, KEY=[a, b, c], KEY=uniform:a:b or KEY=normal:mean:sd"
        )
    })?;
    let key = key.trim().to_string();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(format!("--vary {s}: the key is empty or has an empty part"));
    }
    let spec = spec.trim();
    let num = |p: &str| {
        p.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("--vary {key}: `{}` is not a finite number", p.trim()))
    };
    let count = |n: &str| -> Result<u64, String> {
        let c: u64 = n.trim().parse().map_err(|_| {
            format!(
                "--vary {key}: `{}` is not a count of values (a whole number)",
                n.trim()
            )
        })?;
        if c == 0 {
            return Err(format!("--vary {key}: the grid is empty (0 values)"));
        }
        if c > MAX_CASES {
            return Err(format!(
                "--vary {key}: {c} values is more than a sweep runs ({MAX_CASES} cases at most)"
            ));
        }
        Ok(c)
    };
    if let Some(inner) = spec.strip_prefix('[') {
        let inner = inner
            .strip_suffix(']')
            .ok_or_else(|| format!("--vary {key}={spec}: a list of values ends with `]`"))?;
        let values = inner
            .split(',')
            .map(num)
            .collect::<Result<Vec<f64>, String>>()?;
        if values.len() > MAX_LIST {
            return Err(format!(
                "--vary {key}: a list holds at most {MAX_LIST} values (got {}); use a grid",
                values.len()
            ));
        }
        return Ok(Vary::List { key, values });
    }
    let parts: Vec<&str> = spec.split(':').map(str::trim).collect();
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
        ["log", a, b, n] => {
            let (from, to, count) = (num(a)?, num(b)?, count(n)?);
            if !(from > 0.0 && to > 0.0) {
                return Err(format!(
                    "--vary {key}: a log grid needs positive ends (got {from} and {to})"
                ));
            }
            if count > 1 && from == to {
                return Err(format!("--vary {key}: the range {from}..{to} is empty"));
            }
            Ok(Vary::Log {
                key,
                from,
                to,
                count,
            })
        }
        [a, b, n] => {
            let (from, to, count) = (num(a)?, num(b)?, count(n)?);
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
            "--vary {key}={spec}: expected a:b:n, log:a:b:n, [a, b, c], uniform:a:b or normal:mean:sd"
        )),
    }
}

/// How the random variables are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Sampling {
    /// Independent draws per case.
    Random,
    /// Latin hypercube: with S samples, each variable's range is cut into S strata of
    /// equal probability, and the S samples of a grid point take each stratum once
    /// (the strata's order a seeded permutation per variable, the place within a
    /// stratum drawn per case).
    Lhs,
}

/// The case list: the variables, how many random samples per grid point, the seed.
#[derive(Clone, Debug)]
pub struct Design {
    pub vary: Vec<Vary>,
    pub samples: u64,
    pub seed: u64,
    pub sampling: Sampling,
    /// Per grid-like variable (in `vary` order): its index in `vary` and its count.
    grid: Vec<(usize, u64)>,
    /// Per random variable: its index in `vary`, and its strata (LHS only).
    random: Vec<(usize, Vec<u32>)>,
    cases: u64,
}

impl Design {
    /// Checks the variables together and counts the cases, before anything is
    /// allocated for them.
    pub fn new(
        vary: Vec<Vary>,
        samples: Option<u64>,
        seed: u64,
        sampling: Sampling,
    ) -> Result<Design, String> {
        for (i, v) in vary.iter().enumerate() {
            if vary[..i].iter().any(|w| w.key() == v.key()) {
                return Err(format!(
                    "--vary {}: the key is varied twice; give each key once",
                    v.key()
                ));
            }
        }
        let grid: Vec<(usize, u64)> = vary
            .iter()
            .enumerate()
            .filter_map(|(i, v)| v.values().map(|n| (i, n)))
            .collect();
        let randoms: Vec<usize> = vary
            .iter()
            .enumerate()
            .filter(|(_, v)| v.values().is_none())
            .map(|(i, _)| i)
            .collect();
        let samples = match (samples, randoms.first()) {
            (None, Some(&r)) => {
                return Err(format!(
                    "--vary {}: random ranges need --samples N",
                    vary[r].key()
                ))
            }
            (Some(_), None) => {
                return Err(
                    "--samples: every --vary is a grid or a list, so each sample would repeat the same cases; \
                     give a uniform or normal range, or drop --samples"
                        .into(),
                )
            }
            (Some(0), _) => return Err("--samples: must be at least 1".into()),
            (Some(n), _) => n,
            (None, None) => 1,
        };
        if sampling == Sampling::Lhs && randoms.is_empty() {
            return Err("--design lhs: needs a uniform or normal range to sample".into());
        }
        let too_many = || {
            format!(
                "the sweep has more than {MAX_CASES} cases ({}); split the study into several sweeps",
                describe_product(&vary, samples)
            )
        };
        let mut cases: u64 = samples;
        for &(_, n) in &grid {
            cases = cases.checked_mul(n).ok_or_else(too_many)?;
        }
        if cases > MAX_CASES {
            return Err(too_many());
        }
        if sampling == Sampling::Lhs && samples > MAX_LHS_SAMPLES {
            return Err(format!(
                "--design lhs: at most {MAX_LHS_SAMPLES} samples per grid point (got {samples})"
            ));
        }
        let random = randoms
            .into_iter()
            .enumerate()
            .map(|(k, i)| {
                let strata = if sampling == Sampling::Lhs {
                    let mut p: Vec<u32> = (0..samples as u32).collect();
                    let mut rng = SplitMix::stream(seed, 0x5354_5241_5441 + k as u64);
                    for j in (1..p.len()).rev() {
                        let r = (rng.next_u64() % (j as u64 + 1)) as usize;
                        p.swap(j, r);
                    }
                    p
                } else {
                    Vec::new()
                };
                (i, strata)
            })
            .collect();
        Ok(Design {
            vary,
            samples,
            seed,
            sampling,
            grid,
            random,
            cases,
        })
    }

    /// The number of cases.
    pub fn len(&self) -> u64 {
        self.cases
    }

    pub fn is_empty(&self) -> bool {
        self.cases == 0
    }

    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.vary.iter().map(Vary::key)
    }

    /// The values of case `index` (< `len()`), one per variable in `vary` order.
    pub fn case_into(&self, index: u64, out: &mut Vec<f64>) {
        out.clear();
        out.resize(self.vary.len(), 0.0);
        let sample = index % self.samples;
        let mut point = index / self.samples;
        for &(i, n) in self.grid.iter().rev() {
            out[i] = self.vary[i].value(point % n);
            point /= n;
        }
        if self.random.is_empty() {
            return;
        }
        // Each case has its own stream, so that case i is the same alone or in a list.
        let mut rng = SplitMix::stream(self.seed, index.wrapping_add(1));
        for (i, strata) in &self.random {
            let v = &self.vary[*i];
            out[*i] = match (self.sampling, v) {
                (Sampling::Random, Vary::Normal { mean, sd, .. }) => mean + sd * rng.normal(),
                (Sampling::Random, _) => v.at_quantile(rng.unit()),
                (Sampling::Lhs, _) => {
                    let u = (strata[sample as usize] as f64 + rng.unit()) / self.samples as f64;
                    v.at_quantile(u)
                }
            };
        }
    }

    pub fn case(&self, index: u64) -> Vec<f64> {
        let mut v = Vec::new();
        self.case_into(index, &mut v);
        v
    }

    /// The case's variables as `--set` pairs.
    pub fn case_set(&self, values: &[f64]) -> Vec<(String, String)> {
        self.vary
            .iter()
            .zip(values)
            .map(|(v, x)| (v.key().to_string(), set_value(*x)))
            .collect()
    }

    /// The cases that exercise every value of every grid-like variable once (the
    /// others at case 0's values), and case 0: checked before a sweep starts, so that
    /// a bad value in a range stops it with its key named.
    pub fn probes(&self) -> Vec<Vec<f64>> {
        let first = self.case(0);
        let mut out = vec![first.clone()];
        for &(i, n) in &self.grid {
            // A long grid is probed at its ends and a few points between.
            let picks: Vec<u64> = if n <= 64 {
                (1..n).collect()
            } else {
                (1..=16).map(|k| k * (n - 1) / 16).collect()
            };
            for j in picks {
                let mut c = first.clone();
                c[i] = self.vary[i].value(j);
                out.push(c);
            }
        }
        out
    }

    /// A text that changes whenever the case list would.
    pub fn canonical(&self) -> String {
        format!(
            "{:?}\nsamples={}\nseed={}\nsampling={:?}\n",
            self.vary, self.samples, self.seed, self.sampling
        )
    }
}

fn describe_product(vary: &[Vary], samples: u64) -> String {
    let mut parts: Vec<String> = vary
        .iter()
        .filter_map(|v| v.values().map(|n| format!("{n} values of {}", v.key())))
        .collect();
    if samples > 1 {
        parts.push(format!("{samples} samples"));
    }
    parts.join(" x ")
}

/// A value as `--set` takes it: whole numbers as integers (so that integer fields
/// such as sim.delay take them; float fields accept integers too), others in
/// shortest round-trip form.
pub fn set_value(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v:?}")
    }
}

/// The standard normal quantile: P. J. Acklam's rational approximation, relative
/// error below 1.2e-9 over (0, 1), ample for placing samples in their strata.
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let p_low = 0.02425;
    if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(
        vary: &[&str],
        samples: Option<u64>,
        seed: u64,
        s: Sampling,
    ) -> Result<Design, String> {
        let v = vary
            .iter()
            .map(|a| parse_vary(a))
            .collect::<Result<Vec<_>, _>>()?;
        Design::new(v, samples, seed, s)
    }

    #[test]
    fn grids_lists_and_log_grids_form_a_product_first_slowest() {
        let d = design(
            &["a=0:1:3", "b=[5, -2]", "c=log:0.01:100:5"],
            None,
            0,
            Sampling::Random,
        )
        .unwrap();
        assert_eq!(d.len(), 30);
        assert_eq!(d.case(0), vec![0.0, 5.0, 0.01]);
        assert_eq!(d.case(1), vec![0.0, 5.0, 0.1]);
        assert_eq!(d.case(4), vec![0.0, 5.0, 100.0]);
        assert_eq!(d.case(5), vec![0.0, -2.0, 0.01]);
        assert_eq!(d.case(29), vec![1.0, -2.0, 100.0]);
        let mut all: Vec<Vec<f64>> = (0..30).map(|i| d.case(i)).collect();
        for (i, c) in all.iter().enumerate() {
            assert!(
                (c[2] - 0.01 * 10f64.powi((i % 5) as i32)).abs() < 1e-12 * c[2],
                "{c:?}"
            );
        }
        all.sort_by(|x, y| x.partial_cmp(y).unwrap());
        all.dedup();
        assert_eq!(all.len(), 30, "every combination once");
    }

    #[test]
    fn random_cases_depend_on_the_seed_and_the_index_only() {
        let d = design(
            &["g=1:2:2", "x=uniform:0:1", "y=normal:0:2"],
            Some(500),
            7,
            Sampling::Random,
        )
        .unwrap();
        assert_eq!(d.len(), 1000);
        let again = design(
            &["g=1:2:2", "x=uniform:0:1", "y=normal:0:2"],
            Some(500),
            7,
            Sampling::Random,
        )
        .unwrap();
        let other = design(
            &["g=1:2:2", "x=uniform:0:1", "y=normal:0:2"],
            Some(500),
            8,
            Sampling::Random,
        )
        .unwrap();
        let a: Vec<Vec<f64>> = (0..1000).map(|i| d.case(i)).collect();
        assert!((0..1000).all(|i| again.case(i) == a[i as usize]));
        assert!(
            (0..1000)
                .filter(|&i| other.case(i) == a[i as usize])
                .count()
                == 0
        );
        assert!(a[..500].iter().all(|c| c[0] == 1.0) && a[500..].iter().all(|c| c[0] == 2.0));
        assert!(a.iter().all(|c| (0.0..1.0).contains(&c[1])));
        let mean = a.iter().map(|c| c[2]).sum::<f64>() / 1000.0;
        let sd = (a.iter().map(|c| (c[2] - mean).powi(2)).sum::<f64>() / 999.0).sqrt();
        assert!(
            mean.abs() < 0.2 && (sd - 2.0).abs() < 0.15,
            "mean {mean} sd {sd}"
        );
    }

    #[test]
    fn a_latin_hypercube_takes_every_stratum_once_per_grid_point() {
        let n = 200u64;
        let d = design(
            &["g=[1, 2, 3]", "x=uniform:-1:3", "y=normal:10:2"],
            Some(n),
            3,
            Sampling::Lhs,
        )
        .unwrap();
        assert_eq!(d.len(), 3 * n);
        let mut checked = 0;
        for point in 0..3 {
            let cases: Vec<Vec<f64>> = (0..n).map(|j| d.case(point * n + j)).collect();
            assert!(cases.iter().all(|c| c[0] == (point + 1) as f64));
            // Uniform: each stratum of width 4 / n holds exactly one sample.
            let mut strata: Vec<u64> = cases
                .iter()
                .map(|c| ((c[1] + 1.0) / 4.0 * n as f64) as u64)
                .collect();
            strata.sort();
            assert_eq!(strata, (0..n).collect::<Vec<_>>());
            // Normal: exactly half below the mean, and below mean + sd exactly the
            // strata under the normal CDF at 1 (0.841345 n = 168.27: 168 whole ones,
            // the 169th straddling it).
            let y: Vec<f64> = cases.iter().map(|c| c[2]).collect();
            assert_eq!(y.iter().filter(|v| **v < 10.0).count() as u64, n / 2);
            let below = y.iter().filter(|v| **v < 12.0).count();
            assert!((168..=169).contains(&below), "{below}");
            checked += 1;
        }
        assert_eq!(checked, 3);
        // Seeded: the same seed gives the same cases, another seed others.
        let again = design(
            &["g=[1, 2, 3]", "x=uniform:-1:3", "y=normal:10:2"],
            Some(n),
            3,
            Sampling::Lhs,
        )
        .unwrap();
        let other = design(
            &["g=[1, 2, 3]", "x=uniform:-1:3", "y=normal:10:2"],
            Some(n),
            4,
            Sampling::Lhs,
        )
        .unwrap();
        assert!((0..3 * n).all(|i| again.case(i) == d.case(i)));
        assert!((0..3 * n).filter(|&i| other.case(i) == d.case(i)).count() == 0);
    }

    #[test]
    fn the_normal_quantile_matches_known_values() {
        for (p, x) in [
            (0.5, 0.0),
            (0.975, 1.959_963_984_540_054),
            (0.841_344_746_068_542_9, 1.0),
            (0.001, -3.090_232_306_167_813),
            (1e-10, -6.361_340_902_404_056),
        ] {
            let q = normal_quantile(p);
            assert!(
                (q - x).abs() <= 2e-9 * x.abs().max(1.0),
                "p {p}: {q} against {x}"
            );
        }
    }

    #[test]
    fn designs_that_make_no_sense_are_refused_before_anything_is_allocated() {
        for (vary, samples, sampling, needle) in [
            (
                vec!["controller.lambda=1:2:100000000000"],
                None,
                Sampling::Random,
                "more than a sweep runs",
            ),
            (
                vec!["a=1:2:100000", "b=1:2:100000"],
                None,
                Sampling::Random,
                "100000 values of a x 100000 values of b",
            ),
            (
                vec!["a=1:2:3", "a=uniform:1:2"],
                Some(4),
                Sampling::Random,
                "varied twice",
            ),
            (
                vec!["a=1:2:3"],
                Some(4),
                Sampling::Random,
                "repeat the same cases",
            ),
            (vec!["a=uniform:1:2"], None, Sampling::Random, "--samples"),
            (vec!["a=1:2:3"], None, Sampling::Lhs, "lhs"),
            (
                vec!["a=uniform:1:2"],
                Some(100_000_000),
                Sampling::Lhs,
                "at most",
            ),
            (
                vec!["a=uniform:1:2"],
                Some(0),
                Sampling::Random,
                "at least 1",
            ),
        ] {
            let e = design(&vary, samples, 0, sampling).unwrap_err();
            assert!(e.contains(needle), "{vary:?}: {e}");
        }
        for (arg, needle) in [
            ("k=1:2:0", "empty"),
            ("k=1:1:3", "empty"),
            ("k=uniform:2:1", "empty"),
            ("k=normal:0:-1", "positive"),
            ("k=a:b:3", "finite"),
            ("k=1:2:2.5", "whole number"),
            ("k=log:0:1:3", "positive ends"),
            ("k=[1, x]", "finite"),
            ("k=[1, 2", "ends with"),
            ("=1:2:3", "key"),
            ("a..b=1:2:3", "key"),
            ("k", "expected"),
        ] {
            let e = parse_vary(arg).unwrap_err();
            assert!(e.contains(needle), "{arg}: {e}");
        }
    }

    #[test]
    fn probes_cover_every_grid_value_and_case_zero() {
        let d = design(
            &["a=0:1:3", "b=[5, 6]", "x=uniform:0:1"],
            Some(10),
            1,
            Sampling::Random,
        )
        .unwrap();
        let p = d.probes();
        assert_eq!(p.len(), 1 + 2 + 1);
        assert_eq!(p[0], d.case(0));
        let a: Vec<f64> = p.iter().map(|c| c[0]).collect();
        assert!([0.0, 0.5, 1.0].iter().all(|v| a.contains(v)));
        assert!(p.iter().any(|c| c[1] == 6.0));
    }
}
