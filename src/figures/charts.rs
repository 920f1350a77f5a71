//! What a figure shows: the charts chosen from a run's or a sweep's columns.

use super::render::tick;
use super::table::{Table, TEXT_COLUMNS};
use super::FigureError;

/// One line of a plot, in data coordinates; a point that is not a number
/// breaks the line there.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// Whether two series draw the same points (breaks equal to breaks).
    fn same_points(&self, other: &Series) -> bool {
        let bits = |p: &(f64, f64)| (p.0.to_bits(), p.1.to_bits());
        self.points.len() == other.points.len()
            && self
                .points
                .iter()
                .map(bits)
                .eq(other.points.iter().map(bits))
    }
}

/// How much further than the cobot the reference must move between two drawn
/// rows to count as a jump, and at least how far (m).
const JUMP: (f64, f64) = (10.0, 1e-3);

/// The reference the run visited, `(rx, ry)`, broken where it jumped: between
/// two drawn rows it moved more than [`JUMP`] times as far as the cobot did,
/// `(x, y)` (a closest point that crossed to another part of the path, a
/// follower taking the path up again), which a line would join as if
/// travelled.
fn visited(name: &str, rx: &[f64], ry: &[f64], x: &[f64], y: &[f64]) -> Series {
    let mut points = Vec::new();
    let mut last: Option<usize> = None;
    for i in kept(rx.len()) {
        if !(rx[i].is_finite() && ry[i].is_finite()) {
            continue;
        }
        if let Some(j) = last {
            let moved = (rx[i] - rx[j]).hypot(ry[i] - ry[j]);
            let travelled = (x[i] - x[j]).hypot(y[i] - y[j]);
            if moved > JUMP.1 && !(moved <= JUMP.0 * travelled) {
                points.push((f64::NAN, f64::NAN));
            }
        }
        points.push((rx[i], ry[i]));
        last = Some(i);
    }
    Series {
        name: name.to_string(),
        points,
    }
}

/// One plot of a figure.
#[derive(Clone, Debug)]
pub enum Chart {
    Plane {
        /// Its name for `--panel`.
        name: String,
        title: String,
        x_label: String,
        y_label: String,
        series: Vec<Series>,
        /// Metres on both axes: one scale, so a circle is round.
        equal: bool,
        /// A mark at each point (a sweep's cases).
        marks: bool,
        /// What the floor holds besides the runs (the floor chart's).
        scenery: Scenery,
    },
    /// A path in three task coordinates.
    Space {
        name: String,
        title: String,
        labels: [String; 3],
        points: Vec<(f64, f64, f64)>,
    },
}

impl Chart {
    pub fn name(&self) -> &str {
        match self {
            Chart::Plane { name, .. } | Chart::Space { name, .. } => name,
        }
    }
}

/// What the floor holds besides the runs, as outlines in the plane, m: the
/// real obstacles, the virtual walls' boundaries and the guides.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scenery {
    pub obstacles: Vec<Vec<[f64; 2]>>,
    pub walls: Vec<Vec<[f64; 2]>>,
    pub guides: Vec<Vec<[f64; 2]>>,
}

impl Scenery {
    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty() && self.walls.is_empty() && self.guides.is_empty()
    }
}

/// The most points a series draws: beyond, every k-th (and the last).
pub const MAX_POINTS: usize = 4000;

/// The indices a series of `n` points draws.
pub fn kept(n: usize) -> impl Iterator<Item = usize> {
    let k = n.div_ceil(MAX_POINTS).max(1);
    (0..n)
        .step_by(k)
        .chain((n > 0 && !(n - 1).is_multiple_of(k)).then_some(n - 1))
}

fn series(name: &str, x: &[f64], y: &[f64]) -> Series {
    Series {
        name: name.to_string(),
        points: kept(x.len())
            .map(|i| (x[i], y[i]))
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .collect(),
    }
}

/// The charts of a run's CSV.
pub fn run_charts(t: &Table) -> Result<Vec<Chart>, FigureError> {
    let need = |n: &str| {
        t.column(n).ok_or_else(|| FigureError::NotARun {
            column: n.to_string(),
        })
    };
    let (time, s, x, y) = (need("t")?, need("s")?, need("x")?, need("y")?);
    let (rx, ry) = (need("ref_x")?, need("ref_y")?);
    let theta = t.column("theta");
    let mut charts = vec![Chart::Plane {
        name: "floor".into(),
        title: "The traced path over the planned one (Figs. 8, 9)".into(),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        series: vec![
            visited("planned (visited)", rx, ry, x, y),
            series("traced", x, y),
        ],
        equal: true,
        marks: false,
        scenery: Scenery::default(),
    }];
    charts.push(Chart::Plane {
        name: "error".into(),
        title: "|dR| against the pathlength".into(),
        x_label: "s".into(),
        y_label: "|dR|".into(),
        series: vec![series("|dR|", s, need("err_norm")?)],
        equal: false,
        marks: false,
        scenery: Scenery::default(),
    });
    let mut components = vec![
        series("dx", s, need("err_x")?),
        series("dy", s, need("err_y")?),
    ];
    // A SCARA arm's height, and a heading where the task has one.
    for (label, column) in [("dz", "err_z"), ("dtheta", "err_theta")] {
        if let Some(c) = t.column(column) {
            components.push(series(label, s, c));
        }
    }
    charts.push(Chart::Plane {
        name: "components".into(),
        title: "Error components against the pathlength (Fig. 10)".into(),
        x_label: "s".into(),
        y_label: "dR".into(),
        series: components,
        equal: false,
        marks: false,
        scenery: Scenery::default(),
    });
    // A person who reacts: where the hand meant to go against where it went.
    if let (Some(hx), Some(hy), Some(ix), Some(iy)) = (
        t.column("hand_x"),
        t.column("hand_y"),
        t.column("intent_x"),
        t.column("intent_y"),
    ) {
        charts.push(Chart::Plane {
            name: "person".into(),
            title: "The person's intended path and the handle's".into(),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: vec![series("intent", ix, iy), series("handle", hx, hy)],
            equal: true,
            marks: false,
            scenery: Scenery::default(),
        });
    }
    for (name, prefix, title, unit) in [
        ("steering", "phi_", "Steering angles", "rad"),
        ("rates", "phi_rate_", "Steering rates, commanded", "rad/s"),
        ("slip", "slip_", "Lateral slip (physics plant)", "m/s"),
    ] {
        let columns = t.numbered(prefix);
        if columns.is_empty() {
            continue;
        }
        charts.push(Chart::Plane {
            name: name.into(),
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: unit.into(),
            series: columns.iter().map(|(n, c)| series(n, time, c)).collect(),
            equal: false,
            marks: false,
            scenery: Scenery::default(),
        });
    }
    // What the world is about, where its CSV has it: a payload's swing or
    // slide, the obstacles' contact force and the clearance to them.
    for (name, column, title, unit) in [
        (
            "payload",
            "payload_swing",
            "The load's swing from the vertical",
            "rad",
        ),
        (
            "payload",
            "payload_slide",
            "The box's slide on the deck",
            "m",
        ),
        (
            "contact",
            "contact_force",
            "Contact force of the obstacles",
            "N",
        ),
        ("clearance", "clearance", "Clearance to the obstacles", "m"),
    ] {
        if let Some(c) = t.column(column) {
            charts.push(Chart::Plane {
                name: name.into(),
                title: title.into(),
                x_label: "t [s]".into(),
                y_label: unit.into(),
                series: vec![series(column, time, c)],
                equal: false,
                marks: false,
                scenery: Scenery::default(),
            });
        }
    }
    // The task path in three coordinates, where the heading turns at all (by
    // its own spread, not a padded axis's).
    let turns = theta.is_some_and(|th| {
        let (lo, hi) = th
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        hi - lo > 1e-3
    });
    if let (Some(th), true) = (theta, turns) {
        charts.push(Chart::Space {
            name: "task".into(),
            title: "The task path in (x, y, theta) (Fig. 11)".into(),
            labels: ["x [m]".into(), "y [m]".into(), "theta [rad]".into()],
            points: kept(x.len())
                .map(|i| (x[i], y[i], th[i]))
                .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite())
                .collect(),
        });
    }
    Ok(charts)
}

/// The charts of a sweep's CSV: each metric that varies against the first varied
/// value, one line per combination of the other varied values (sorted by the
/// first), a mark at each case.
pub fn sweep_charts(t: &Table) -> Result<Vec<Chart>, FigureError> {
    let keys = t.sweep.clone().unwrap_or_default();
    let key = keys.first().ok_or(FigureError::NoVariedKey)?;
    let x = t.column(key).ok_or_else(|| FigureError::NoColumn {
        column: key.clone(),
    })?;
    let others: Vec<(&String, &[f64])> = keys[1..]
        .iter()
        .filter_map(|k| t.column(k).map(|c| (k, c)))
        .collect();
    // The cases of each combination of the other values, in first-seen order.
    let mut groups: Vec<(Vec<u64>, Vec<usize>)> = Vec::new();
    for i in 0..x.len() {
        let id: Vec<u64> = others.iter().map(|(_, c)| c[i].to_bits()).collect();
        match groups.iter_mut().find(|g| g.0 == id) {
            Some(g) => g.1.push(i),
            None => groups.push((id, vec![i])),
        }
    }
    for g in &mut groups {
        g.1.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    }
    let start = t.header.iter().position(|h| h == "status").unwrap_or(0) + 1;
    let mut charts = Vec::new();
    for name in &t.header[start..] {
        let y = t.column(name).unwrap_or(&[]);
        let finite: Vec<f64> = y.iter().copied().filter(|v| v.is_finite()).collect();
        // A metric the sweep did not change says nothing against the value.
        if TEXT_COLUMNS.contains(&name.as_str())
            || finite.is_empty()
            || finite.iter().all(|v| *v == finite[0])
        {
            continue;
        }
        let series = groups
            .iter()
            .map(|(_, cases)| {
                let label = others
                    .iter()
                    .map(|(k, c)| format!("{k} = {}", tick(c[cases[0]])))
                    .collect::<Vec<_>>()
                    .join(", ");
                Series {
                    name: if label.is_empty() {
                        name.clone()
                    } else {
                        label
                    },
                    points: cases
                        .iter()
                        .map(|&i| (x[i], y[i]))
                        .filter(|(a, b)| a.is_finite() && b.is_finite())
                        .collect(),
                }
            })
            .collect();
        charts.push(Chart::Plane {
            name: name.clone(),
            title: format!("{name} against {key}"),
            x_label: key.clone(),
            y_label: name.to_string(),
            series,
            equal: false,
            marks: true,
            scenery: Scenery::default(),
        });
    }
    if charts.is_empty() {
        return Err(FigureError::NothingVaries);
    }
    Ok(charts)
}

/// The charts of a CSV (a run's or a sweep's), or its one chart `panel`.
pub fn charts(t: &Table, panel: Option<&str>) -> Result<Vec<Chart>, FigureError> {
    let mut charts = if t.sweep.is_some() {
        sweep_charts(t)?
    } else {
        run_charts(t)?
    };
    if let Some(p) = panel {
        let names: Vec<String> = charts.iter().map(|c| c.name().to_string()).collect();
        charts.retain(|c| c.name() == p);
        if charts.is_empty() {
            return Err(FigureError::NoPanel {
                panel: p.to_string(),
                has: names,
            });
        }
    }
    Ok(charts)
}

/// The charts of several runs' CSVs over each other: each chart of the first run,
/// with the same chart of every other run added to it, its series named by the
/// run (`label: series`). A chart one of them lacks is drawn from those that
/// have it.
pub fn overlay(runs: &[(String, Table)], panel: Option<&str>) -> Result<Vec<Chart>, FigureError> {
    let mut merged: Vec<Chart> = Vec::new();
    for (label, t) in runs {
        if t.sweep.is_some() {
            return Err(FigureError::SweepAmongRuns {
                label: label.clone(),
            });
        }
        let drawn = charts(t, panel).map_err(|e| FigureError::Of {
            label: label.clone(),
            error: Box::new(e),
        })?;
        for chart in drawn {
            let Chart::Plane { name, series, .. } = &chart else {
                // The task path in (x, y, theta): the first run's.
                if !merged.iter().any(|c| c.name() == chart.name()) {
                    merged.push(chart);
                }
                continue;
            };
            let named: Vec<Series> = series
                .iter()
                .map(|s| Series {
                    name: format!("{label}: {}", s.name),
                    points: s.points.clone(),
                })
                .collect();
            match merged.iter_mut().find(|c| c.name() == name) {
                Some(Chart::Plane { series: all, .. }) => {
                    for (s, mut n) in series.iter().zip(named) {
                        // A series every run shares (the same intent, the same
                        // planned path) is drawn once, under its own name.
                        match all.iter_mut().find(|a| a.same_points(&n)) {
                            Some(a) => a.name = s.name.clone(),
                            None => {
                                n.points.shrink_to_fit();
                                all.push(n);
                            }
                        }
                    }
                }
                _ => {
                    let mut chart = chart.clone();
                    if let Chart::Plane { series, .. } = &mut chart {
                        *series = named;
                    }
                    merged.push(chart);
                }
            }
        }
    }
    Ok(merged)
}
