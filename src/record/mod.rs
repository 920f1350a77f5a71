//! Recording beside the loop: a sink that streams a run to Rerun, live to a
//! viewer and/or to an `.rrd` file. Per-step series are buffered and sent as
//! columns (one chunk per group per batch), static data once, so that logging
//! every step at 1 kHz stays cheap.
//!
//! Entity tree (docs/recordings.md, "Timelines and the entity tree"):
//! - `world/file`, `world/settings`: the world file and the run's settings (static documents)
//! - `task/planned`: the planned path (static strip); `task/traced`: the path traced;
//!   `task/R`, `task/R_p`: the configuration and the reference point, per step
//! - `floor/...`: the floor plan, 2D in metres (y flipped up by `floor`'s own
//!   transform): the cobot (Scooter's chassis and wheels, or the jib's boom and
//!   cart), `floor/handle_force`, `floor/traced` and `floor/planned` (the path and
//!   the planned path where the reference went)
//! - plots, one entity per group with one named series per scalar, each a CSV
//!   column under its CSV name, as the registry of columns says
//!   (`output::columns`, a column's `plot`): `plots/error`, `plots/path`,
//!   `plots/steering/phi`, `plots/steering/rate`, `plots/steering/rate_measured`,
//!   `plots/slip`, `plots/force`, `plots/kinetic_energy` (physics),
//!   `plots/disagreement` (with faults), `plots/mode` (with fixtures or faults),
//!   `plots/penetration` (with fixtures), `plots/payload`, `plots/contact/force`
//!   and `plots/contact/clearance` (real obstacles); `plots/joints` (an arm's
//!   joints, from its joint solution)
//! - `floor/contacts`: where the strongest contact with an obstacle pushes
//! - a person who reacts: `floor/intent` (the intended hand position, per step) and
//!   `floor/intent/path` (static); `plots/person/x`, `plots/person/y` (handle and
//!   intent), `plots/person/effort` (|F|, power), `plots/person/passivity` (work
//!   in, passivity margin)
//! - `floor/payload` (and `floor/payload/rope` on the jib): a payload's centre
//! - `floor/fixtures/walls/<i>`, `floor/fixtures/guides/<i>`: the fixtures' outlines (static)
//! - `events`: start, reversals, singularities, skids, holds, switches, end (text log)

mod floor;
mod open;
pub mod rerun;
mod viewer;

pub use open::open_run;
pub use viewer::{blueprint, Features, Sinks, VIEWER_HINT};

use crate::sim::{Event, Sink, StepRow};
use floor::FloorRows;
use rerun::{RecordingStream, TimeColumn};

/// Rows buffered before a batch of columns is sent.
const BATCH: usize = 8192;
/// Points kept of the traced path (it is thinned beyond), so memory is bounded.
const TRACE_CAP: usize = 50_000;

pub use crate::cobot::Body;

pub struct RerunSink<const N: usize, const C: usize> {
    rec: RecordingStream,
    body: Body,
    frame: crate::cobot::BodyFrame,
    physics: bool,
    /// Draw the floor every n-th logged row.
    floor_every: u64,
    steps: Vec<i64>,
    times: Vec<f64>,
    series: Vec<Group<N, C>>,
    r: Vec<[f32; 3]>,
    rp: Vec<[f32; 3]>,
    traced: Trace<3>,
    /// The reference point's path in the floor plan: the planned path where the
    /// run went (framing the plan on the motion, not on the whole path).
    reference: Trace<2>,
    floor_rows: FloorRows,
    /// A person who reacts: the floor shows the intended hand position.
    person: bool,
    /// A body drawn as a chain: its points at a configuration (the architecture's
    /// `chain_points`, on a copy of the cobot), and the buffer they go into.
    chain: Option<ChainPoints<N>>,
    chain_buffer: Vec<[f64; 2]>,
}

type ChainPoints<const N: usize> =
    Box<dyn Fn(&nalgebra::SVector<f64, N>, &mut Vec<[f64; 2]>) + Send>;

/// One plotted group: `width` scalars per row, buffered flat, filled from a row by
/// `fill`.
struct Group<const N: usize, const C: usize> {
    entity: String,
    width: usize,
    fill: Filler<N, C>,
    values: Vec<f64>,
}

/// How a row fills a group's values (appending one per series).
type Filler<const N: usize, const C: usize> = Box<dyn FnMut(&StepRow<N, C>, &mut Vec<f64>) + Send>;

fn p3<const N: usize>(v: &nalgebra::SVector<f64, N>) -> [f32; 3] {
    [
        v[0] as f32,
        v[1] as f32,
        if N >= 3 { v[2] as f32 } else { 0.0 },
    ]
}

impl<const N: usize, const C: usize> RerunSink<N, C> {
    /// Starts a recording of cobot `arch` (its coordinates name the series, its
    /// body and frame draw the floor): static documents and the planned path, once.
    pub fn new<A: crate::cobot::Architecture<N, C>>(
        rec: RecordingStream,
        arch: &A,
        features: &Features,
        planned: &[nalgebra::SVector<f64, N>],
        world_text: &str,
        settings: &str,
    ) -> rerun::RecordingStreamResult<Self> {
        let (body, frame) = (arch.body(), A::FRAME);
        let columns = &features.columns;
        let physics = columns.physics;
        rec.set_log_time_enabled(false);
        rec.log_static(
            "world/file",
            &rerun::TextDocument::new(world_text).with_media_type(rerun::MediaType::plain_text()),
        )?;
        rec.log_static(
            "world/settings",
            &rerun::TextDocument::new(settings).with_media_type(rerun::MediaType::markdown()),
        )?;
        let strip: Vec<[f32; 3]> = planned.iter().map(p3).collect();
        rec.log_static(
            "task/planned",
            &rerun::LineStrips3D::new([strip]).with_colors([rerun::Color::from_rgb(120, 120, 120)]),
        )?;
        // The floor plan is 2D, in metres; the 2D view draws y downward, so the plan
        // is flipped to read y up.
        rec.log_static("floor", &rerun::Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        if let Body::Chassis { outline } = &body {
            let mut outline: Vec<[f32; 2]> =
                outline.iter().map(|w| [w[0] as f32, w[1] as f32]).collect();
            outline.push(outline[0]);
            rec.log_static(
                "floor/chassis/outline",
                &rerun::LineStrips2D::new([outline]),
            )?;
        }
        // Series are grouped by what they plot together: one entity per group with one
        // scalar per series each row, which keeps the per-row overhead (row ids) of
        // the recording small. The groups are the registry of columns' plots: each
        // series is a CSV column, named as the CSV names it.
        let mut series: Vec<Group<N, C>> = Vec::new();
        for plot in columns.plots(features.fixtures, features.faults) {
            // Each series its own colour (the palette repeats past ten).
            let colors = (0..plot.names.len()).map(|i| {
                let [r, g, b] = PALETTE[i % PALETTE.len()];
                rerun::Color::from_rgb(r, g, b)
            });
            rec.log_static(
                plot.entity,
                &rerun::SeriesLines::new()
                    .with_names(plot.names.iter().map(|n| n.as_str()))
                    .with_colors(colors),
            )?;
            let cols = plot.columns;
            series.push(Group {
                entity: plot.entity.to_string(),
                width: plot.names.len(),
                fill: Box::new(move |r, v| {
                    for c in &cols {
                        c.push_values(r, v);
                    }
                }),
                values: Vec::with_capacity(BATCH * plot.names.len()),
            });
        }
        let chained = matches!(body, Body::Chain);
        // An arm's joint angles, from its own joint solution (on a copy).
        let joints = arch.joint_count();
        if joints > 0 {
            let names: Vec<String> = (0..joints).map(|j| format!("joint {j}")).collect();
            rec.log_static(
                "plots/joints",
                &rerun::SeriesLines::new()
                    .with_names(names.iter().map(|n| n.as_str()))
                    .with_colors((0..joints).map(|i| {
                        let [r, g, b] = PALETTE[i % PALETTE.len()];
                        rerun::Color::from_rgb(r, g, b)
                    })),
            )?;
            let arch = arch.clone();
            series.push(Group {
                entity: "plots/joints".to_string(),
                width: joints,
                fill: Box::new(move |r, v| arch.joint_angles(&r.config, v)),
                values: Vec::with_capacity(BATCH * joints),
            });
        }
        Ok(RerunSink {
            rec,
            body,
            frame,
            physics,
            floor_every: 10,
            steps: Vec::with_capacity(BATCH),
            times: Vec::with_capacity(BATCH),
            series,
            r: Vec::with_capacity(BATCH),
            rp: Vec::with_capacity(BATCH),
            traced: Trace::default(),
            reference: Trace::default(),
            floor_rows: FloorRows::default(),
            person: false,
            chain: chained.then(|| {
                let arch = arch.clone();
                Box::new(
                    move |r: &nalgebra::SVector<f64, N>, out: &mut Vec<[f64; 2]>| {
                        arch.chain_points(r, out)
                    },
                ) as ChainPoints<N>
            }),
            chain_buffer: Vec::new(),
        })
    }

    fn flush_columns(&mut self) -> rerun::RecordingStreamResult<()> {
        self.flush_floor()?;
        if self.steps.is_empty() {
            return Ok(());
        }
        let index = || {
            [
                TimeColumn::new_sequence("step", self.steps.iter().copied()),
                TimeColumn::new_duration_secs("sim_time", self.times.iter().copied()),
            ]
        };
        let rows = self.steps.len();
        for g in &mut self.series {
            self.rec.send_columns(
                g.entity.as_str(),
                index(),
                rerun::Scalars::new(g.values.drain(..))
                    .columns(std::iter::repeat_n(g.width, rows))?,
            )?;
        }
        self.rec.send_columns(
            "task/R",
            index(),
            rerun::Points3D::new(self.r.drain(..)).columns_of_unit_batches()?,
        )?;
        self.rec.send_columns(
            "task/R_p",
            index(),
            rerun::Points3D::new(self.rp.drain(..)).columns_of_unit_batches()?,
        )?;
        // The traced path so far, at the batch's last time.
        self.rec
            .set_time_sequence("step", *self.steps.last().unwrap());
        self.rec
            .set_duration_secs("sim_time", *self.times.last().unwrap());
        self.rec.log(
            "task/traced",
            &rerun::LineStrips3D::new([self.traced.points.clone()]),
        )?;
        // The same path in the floor plan, over the planned path where it went.
        self.rec.log(
            "floor/traced",
            &rerun::LineStrips2D::new([self
                .traced
                .points
                .iter()
                .map(|p| [p[0], p[1]])
                .collect::<Vec<_>>()])
            .with_radii([0.004]),
        )?;
        self.rec.log(
            "floor/planned",
            &rerun::LineStrips2D::new([self.reference.points.clone()])
                .with_colors([rerun::Color::from_rgb(120, 120, 120)])
                .with_radii([0.004]),
        )?;
        self.steps.clear();
        self.times.clear();
        Ok(())
    }

    /// A person who reacts: draws the intended hand path on the floor (static) and
    /// plots the handle against the intent, the person's force and power, and the
    /// passivity ledger (the work put in, and the margin over the energy gained).
    pub fn draw_person(&mut self, intent: &[[f64; 2]]) -> rerun::RecordingStreamResult<()> {
        let strip: Vec<[f32; 2]> = intent.iter().map(|q| [q[0] as f32, q[1] as f32]).collect();
        self.rec.log_static(
            "floor/intent/path",
            &rerun::LineStrips2D::new([strip]).with_colors([rerun::Color::from_rgb(255, 127, 14)]),
        )?;
        self.rec.log_static(
            "floor/intent",
            &rerun::Points2D::update_fields()
                .with_colors([rerun::Color::from_rgb(255, 127, 14)])
                .with_radii([0.02]),
        )?;
        type Fill<const N: usize, const C: usize> = fn(&StepRow<N, C>, &mut Vec<f64>);
        let groups: [(&str, [&str; 2], Fill<N, C>); 4] = [
            ("plots/person/x", ["handle x", "intent x"], |r, v| {
                v.extend([r.hand.point[0], r.hand.intent[0]])
            }),
            ("plots/person/y", ["handle y", "intent y"], |r, v| {
                v.extend([r.hand.point[1], r.hand.intent[1]])
            }),
            (
                "plots/person/effort",
                ["force |F| (N)", "power (W)"],
                |r, v| v.extend([r.hand.force[0].hypot(r.hand.force[1]), r.hand.power]),
            ),
            (
                "plots/person/passivity",
                ["work in (J)", "passivity margin (J)"],
                |r, v| v.extend([r.energy_in, r.passivity_margin]),
            ),
        ];
        for (entity, names, fill) in groups {
            self.rec.log_static(
                entity,
                &rerun::SeriesLines::new().with_names(names).with_colors(
                    PALETTE[..2]
                        .iter()
                        .map(|&[r, g, b]| rerun::Color::from_rgb(r, g, b)),
                ),
            )?;
            self.series.push(Group {
                entity: entity.to_string(),
                width: 2,
                fill: Box::new(fill),
                values: Vec::with_capacity(BATCH * 2),
            });
        }
        self.person = true;
        Ok(())
    }

    /// Sends what is buffered and flushes the stream: call on every exit path. A
    /// flush that fails is an error, so the caller keeps the recording as partial.
    pub fn finish(&mut self) -> std::io::Result<()> {
        self.flush_columns().map_err(std::io::Error::other)?;
        self.rec.flush_blocking().map_err(std::io::Error::other)
    }
}

/// A path drawn as the run goes: points at least `spacing` apart (taxicab), and
/// past [`TRACE_CAP`] every other point kept and the spacing doubled, so that
/// memory does not grow with the run.
struct Trace<const D: usize> {
    points: Vec<[f32; D]>,
    spacing: f32,
}

impl<const D: usize> Default for Trace<D> {
    fn default() -> Self {
        Trace {
            points: Vec::new(),
            spacing: 1e-3,
        }
    }
}

impl<const D: usize> Trace<D> {
    fn push(&mut self, p: [f32; D]) {
        let far =
            |q: &[f32; D]| q.iter().zip(&p).map(|(a, b)| (a - b).abs()).sum::<f32>() > self.spacing;
        if self.points.last().is_none_or(far) {
            self.points.push(p);
            if self.points.len() >= TRACE_CAP {
                self.points = self.points.iter().step_by(2).copied().collect();
                self.spacing *= 2.0;
            }
        }
    }
}

/// Ten distinct colours for a plot group's series (Tableau 10).
const PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

fn io(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(format!("recording: {e}"))
}

impl<const N: usize, const C: usize> Sink<N, C> for RerunSink<N, C> {
    fn row(&mut self, row: &StepRow<N, C>) -> std::io::Result<()> {
        self.steps.push(row.step as i64);
        self.times.push(row.time);
        for g in &mut self.series {
            (g.fill)(row, &mut g.values);
        }
        let p = p3(&row.config);
        self.r.push(p);
        let rp = p3(&row.reference);
        self.rp.push(rp);
        self.traced.push(p);
        self.reference.push([rp[0], rp[1]]);
        if row.step.is_multiple_of(self.floor_every) {
            self.floor(row);
        }
        if self.steps.len() >= BATCH {
            self.flush_columns().map_err(io)?;
        }
        Ok(())
    }

    fn event(&mut self, event: &Event) -> std::io::Result<()> {
        let t = event.time();
        let level = match event {
            Event::Singularity { .. } => rerun::TextLogLevel::ERROR,
            Event::Skid { .. }
            | Event::CvtSingular { .. }
            | Event::FaultInjected { .. }
            | Event::Hold { .. }
            | Event::Contact { .. }
            | Event::PathEnd { .. } => rerun::TextLogLevel::WARN,
            _ => rerun::TextLogLevel::INFO,
        };
        self.rec.set_duration_secs("sim_time", t);
        self.rec
            .log(
                "events",
                &rerun::TextLog::new(event.to_string()).with_level(level),
            )
            .map_err(io)
    }
}
