//! The chatter measure every run is held to (docs/physics.md, "Invariants"):
//! away from switches and events, at most [`SHARE`] of a commanded steering
//! rate's successive changes may alternate in sign, or else its 95th-percentile
//! change from one logged step to the next must stay within [`JUMP`] rad/s. One
//! measure for the bundled worlds' CSVs and the fuzz suite's rows.

use cobot::sim::StepRow;

pub const SHARE: f64 = 0.1;
pub const JUMP: f64 = 0.05;
/// Rows either side of a switch, a skid, a contact or a stop left out.
pub const MARGIN: usize = 20;
/// Changes of a commanded rate below this (rad/s a step) are rounding, not a
/// cycle: a cobot at rest against an obstacle flips its rates' last bits, 5e-11
/// rad/s, which no servo resolves.
pub const ROUNDING: f64 = 1e-6;

/// The worst chatter of a run: which rate column, the share of its changes that
/// alternate in sign, its 95th-percentile change (rad/s), and when four changes
/// in a row first alternated (s; NaN if never).
#[derive(Clone, Debug)]
pub struct Chatter {
    pub column: usize,
    pub share: f64,
    pub p95: f64,
    pub from: f64,
    /// The share of the run's steps the measure could read (away from events).
    pub measured: f64,
}

impl Chatter {
    /// Whether it breaks the invariant.
    pub fn breaks(&self) -> bool {
        self.share > SHARE && self.p95 > JUMP
    }
}

/// The measure over `time`, the commanded rates `rates[row][column]` and the
/// event marks `marks[row][k]` (a mode, a skid, a contact or a stop: a row where
/// one changes, or where a stop starts or ends, is an event).
pub fn worst(time: &[f64], rates: &[Vec<f64>], marks: &[Vec<f64>]) -> Option<Chatter> {
    let n = rates.len();
    let mut near = vec![false; n];
    for i in 1..n {
        if marks[i] != marks[i - 1] {
            near[i.saturating_sub(MARGIN)..(i + MARGIN + 1).min(n)].fill(true);
        }
    }
    let columns = rates.first().map_or(0, Vec::len);
    let mut worst: Option<Chatter> = None;
    for j in 0..columns {
        let rate: Vec<f64> = rates.iter().map(|r| r[j]).collect();
        let (mut alternating, mut jumps, mut run, mut from) = (0usize, Vec::new(), 0, f64::NAN);
        for i in (2..n).filter(|&i| !(near[i] || near[i - 1] || near[i - 2])) {
            let (a, b) = (rate[i - 1] - rate[i - 2], rate[i] - rate[i - 1]);
            jumps.push(b.abs());
            if a * b < 0.0 && a.abs() > ROUNDING && b.abs() > ROUNDING {
                alternating += 1;
                run += 1;
                if run == 4 && from.is_nan() {
                    from = time[i];
                }
            } else {
                run = 0;
            }
        }
        if jumps.is_empty() {
            continue;
        }
        let share = alternating as f64 / jumps.len() as f64;
        jumps.sort_by(f64::total_cmp);
        let p95 = jumps[(0.95 * (jumps.len() - 1) as f64) as usize];
        if worst.as_ref().is_none_or(|w| share > w.share) {
            worst = Some(Chatter {
                column: j,
                share,
                p95,
                from,
                measured: jumps.len() as f64 / n as f64,
            });
        }
    }
    worst
}

/// The measure over a run's rows.
pub fn of_rows<const N: usize, const C: usize>(rows: &[StepRow<N, C>]) -> Option<Chatter> {
    let time: Vec<f64> = rows.iter().map(|r| r.time).collect();
    let rates: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| r.steering_rate.iter().copied().collect())
        .collect();
    let marks: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| {
            let mut m = vec![
                r.mode.code(),
                r.plant.contacts,
                f64::from(u8::from(r.plant.stop_force > 0.0)),
            ];
            m.extend(r.plant.skid.iter());
            m
        })
        .collect();
    worst(&time, &rates, &marks)
}

/// Panics, naming `name` and the worst case, if the run's rows chatter.
pub fn assert_none<const N: usize, const C: usize>(name: &str, rows: &[StepRow<N, C>]) {
    if let Some(w) = of_rows(rows) {
        assert!(
            !w.breaks(),
            "{name}: chatter on CVT {}: {:.3} of its changes alternate, 95th-percentile change {:.3} rad/s, from t = {:.3} s",
            w.column,
            w.share,
            w.p95,
            w.from
        );
    }
}
