//! Recording beside the loop: a sink that streams a run to Rerun, live to a
//! viewer and/or to an `.rrd` file. Per-step series are buffered and sent as
//! columns (one chunk per group per batch), static data once, so that logging
//! every step at 1 kHz stays cheap.
//!
//! Entity tree (README, "Recordings"):
//! - `world/file`, `world/settings`: the world file and the run's settings (static documents)
//! - `task/planned`: the planned path (static strip); `task/traced`: the path traced;
//!   `task/R`, `task/R_p`: the configuration and the reference point, per step
//! - `floor/...`: the cobot in the floor plane (Scooter's chassis and wheels, or the
//!   jib's boom and cart) and `floor/handle_force`
//! - plots, one entity per group with one named series per scalar:
//!   `plots/error` (each coordinate of dR, then its norm), `plots/path` (s_p, s_p',
//!   speed), `plots/steering/phi`, `plots/steering/rate` (commanded),
//!   `plots/steering/rate_measured` (one per CVT), `plots/slip`, `plots/force` (one
//!   per CVT), `plots/kinetic_energy`, `plots/disagreement`, `plots/mode` (mode: 0
//!   following the path, 1 holding after a detected fault, 2 free, 3 on a wall, 4 on
//!   a guide; and the active fixture's index), `plots/penetration` (m)
//! - `floor/fixtures/walls/<i>`, `floor/fixtures/guides/<i>`: the fixtures' outlines (static)
//! - `events`: start, reversals, singularities, skids, holds, switches, end (text log)

use crate::sim::{Event, Sink, StepRow};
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
    traced: Vec<[f32; 3]>,
    trace_spacing: f32,
    floor_rows: FloorRows,
}

/// One plotted group: `width` scalars per row, buffered flat, filled from a row by
/// `fill`.
struct Group<const N: usize, const C: usize> {
    entity: String,
    width: usize,
    fill: fn(&StepRow<N, C>, &mut Vec<f64>),
    values: Vec<f64>,
}

/// The floor view's rows, buffered like the series.
#[derive(Default)]
struct FloorRows {
    steps: Vec<i64>,
    times: Vec<f64>,
    translations: Vec<[f32; 3]>,
    angles: Vec<f32>,
    wheel_origins: Vec<[f32; 3]>,
    wheel_vectors: Vec<[f32; 3]>,
    booms: Vec<[[f32; 3]; 2]>,
    force_origins: Vec<[f32; 3]>,
    force_vectors: Vec<[f32; 3]>,
}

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
        physics: bool,
        planned: &[nalgebra::SVector<f64, N>],
        world_text: &str,
        settings: &str,
    ) -> rerun::RecordingStreamResult<Self> {
        let (coordinates, body, frame) = (A::COORDINATES, arch.body(), A::FRAME);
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
        if let Body::Chassis { outline } = &body {
            let mut outline: Vec<[f32; 3]> = outline
                .iter()
                .map(|w| [w[0] as f32, w[1] as f32, 0.0])
                .collect();
            outline.push(outline[0]);
            rec.log_static(
                "floor/chassis/outline",
                &rerun::LineStrips3D::new([outline]),
            )?;
        }
        // Series are grouped by what they plot together: one entity per group with one
        // scalar per series each row, which keeps the per-row overhead (row ids) of
        // the recording small.
        // Each group names its series and says how a row fills them, side by side, so
        // that names and values cannot fall out of step.
        let per_cvt = |p: &str| (0..C).map(|i| format!("{p}{i}")).collect::<Vec<String>>();
        let one = |n: &str| vec![n.to_string()];
        let mut error: Vec<String> = coordinates.iter().map(|c| c.to_string()).collect();
        error.push("norm".into());
        type Fill<const N: usize, const C: usize> = fn(&StepRow<N, C>, &mut Vec<f64>);
        let mut groups: Vec<(&str, Vec<String>, Fill<N, C>)> = vec![
            ("plots/error", error, |r, v| {
                v.extend(r.error.iter().copied());
                v.push(r.error.norm());
            }),
            (
                "plots/path",
                vec!["s_p".into(), "s_p'".into(), "speed".into()],
                |r, v| v.extend([r.sp, r.dsp, r.speed]),
            ),
            ("plots/steering/phi", per_cvt("phi_"), |r, v| {
                v.extend(r.steering.iter().copied())
            }),
            ("plots/steering/rate", per_cvt("commanded rate "), |r, v| {
                v.extend(r.steering_rate.iter().copied())
            }),
            (
                "plots/steering/rate_measured",
                per_cvt("measured rate "),
                |r, v| v.extend(r.plant.steering_rate.iter().copied()),
            ),
        ];
        if physics {
            groups.push(("plots/slip", per_cvt("slip "), |r, v| {
                v.extend(r.plant.slip.iter().copied())
            }));
            groups.push(("plots/force", per_cvt("force "), |r, v| {
                v.extend(r.plant.force.iter().copied())
            }));
            groups.push(("plots/kinetic_energy", one("kinetic energy"), |r, v| {
                v.push(r.plant.kinetic_energy)
            }));
        }
        groups.push(("plots/disagreement", one("disagreement"), |r, v| {
            v.push(r.plant.disagreement)
        }));
        groups.push((
            "plots/mode",
            vec![
                "mode (0 path, 1 hold, 2 free, 3 wall, 4 guide)".into(),
                "fixture".into(),
            ],
            |r, v| v.extend([r.mode, r.fixture]),
        ));
        groups.push(("plots/penetration", one("penetration"), |r, v| {
            v.push(r.penetration)
        }));
        for (entity, names, _) in &groups {
            rec.log_static(
                *entity,
                &rerun::SeriesLines::new().with_names(names.iter().map(|n| n.as_str())),
            )?;
        }
        let series = groups
            .into_iter()
            .map(|(e, names, fill)| Group {
                entity: e.to_string(),
                width: names.len(),
                fill,
                values: Vec::with_capacity(BATCH * names.len()),
            })
            .collect();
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
            traced: Vec::new(),
            trace_spacing: 1e-3,
            floor_rows: FloorRows::default(),
        })
    }

    /// Draws the virtual fixtures on the floor, once: walls in red, guides in green.
    pub fn draw_fixtures(
        &self,
        walls: &[Vec<[f64; 2]>],
        guides: &[Vec<[f64; 2]>],
    ) -> rerun::RecordingStreamResult<()> {
        let strip = |p: &Vec<[f64; 2]>| {
            p.iter()
                .map(|q| [q[0] as f32, q[1] as f32, 0.0])
                .collect::<Vec<[f32; 3]>>()
        };
        for (i, w) in walls.iter().enumerate() {
            self.rec.log_static(
                format!("floor/fixtures/walls/{i}"),
                &rerun::LineStrips3D::new([strip(w)])
                    .with_colors([rerun::Color::from_rgb(220, 60, 60)]),
            )?;
        }
        for (i, g) in guides.iter().enumerate() {
            self.rec.log_static(
                format!("floor/fixtures/guides/{i}"),
                &rerun::LineStrips3D::new([strip(g)])
                    .with_colors([rerun::Color::from_rgb(60, 180, 90)]),
            )?;
        }
        Ok(())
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
            &rerun::LineStrips3D::new([self.traced.clone()]),
        )?;
        self.steps.clear();
        self.times.clear();
        Ok(())
    }

    /// Buffers the floor view of one row: Scooter's chassis pose and wheel headings,
    /// or the jib's boom and cart, and the handle force.
    fn floor(&mut self, row: &StepRow<N, C>) {
        let c = &row.config;
        let f = &mut self.floor_rows;
        f.steps.push(row.step as i64);
        f.times.push(row.time);
        let at = [c[0] as f32, c[1] as f32, 0.0];
        match &self.body {
            Body::Chassis { outline } => {
                let th = self.frame.angle(c);
                f.translations.push(at);
                f.angles.push(th as f32);
                let (s, co) = th.sin_cos();
                for (i, w) in outline.iter().enumerate() {
                    let phi = row.steering[i.min(C - 1)];
                    f.wheel_origins.push([
                        (c[0] + co * w[0] - s * w[1]) as f32,
                        (c[1] + s * w[0] + co * w[1]) as f32,
                        0.0,
                    ]);
                    f.wheel_vectors.push([
                        (0.08 * phi.cos()) as f32,
                        (0.08 * phi.sin()) as f32,
                        0.0,
                    ]);
                }
            }
            Body::Boom { pivot } => {
                f.booms.push([[pivot[0] as f32, pivot[1] as f32, 0.0], at]);
                f.translations.push(at);
            }
            Body::Point => f.translations.push(at),
        }
        let w = &row.plant.wrench;
        f.force_origins.push(at);
        f.force_vectors
            .push([(0.01 * w[0]) as f32, (0.01 * w[1]) as f32, 0.0]);
    }

    fn flush_floor(&mut self) -> rerun::RecordingStreamResult<()> {
        let f = std::mem::take(&mut self.floor_rows);
        if f.steps.is_empty() {
            return Ok(());
        }
        let n = f.steps.len();
        let index = || {
            [
                TimeColumn::new_sequence("step", f.steps.iter().copied()),
                TimeColumn::new_duration_secs("sim_time", f.times.iter().copied()),
            ]
        };
        let rec = &self.rec;
        match &self.body {
            Body::Chassis { .. } => {
                let rotations = f.angles.iter().map(|a| {
                    rerun::RotationAxisAngle::new([0.0, 0.0, 1.0], rerun::Angle::from_radians(*a))
                });
                rec.send_columns(
                    "floor/chassis",
                    index(),
                    rerun::Transform3D::update_fields()
                        .with_many_translation(f.translations.iter().copied())
                        .with_many_rotation_axis_angle(rotations)
                        .columns_of_unit_batches()?,
                )?;
                let per = f.wheel_origins.len() / n;
                rec.send_columns(
                    "floor/wheels",
                    index(),
                    rerun::Arrows3D::update_fields()
                        .with_vectors(f.wheel_vectors.iter().copied())
                        .with_origins(f.wheel_origins.iter().copied())
                        .columns(std::iter::repeat_n(per, n))?,
                )?;
            }
            Body::Boom { .. } => {
                rec.send_columns(
                    "floor/boom",
                    index(),
                    rerun::LineStrips3D::update_fields()
                        .with_strips(f.booms.iter().copied())
                        .columns_of_unit_batches()?,
                )?;
                rec.send_columns(
                    "floor/cart",
                    index(),
                    rerun::Points3D::update_fields()
                        .with_positions(f.translations.iter().copied())
                        .columns_of_unit_batches()?,
                )?;
            }
            Body::Point => {
                rec.send_columns(
                    "floor/cobot",
                    index(),
                    rerun::Points3D::update_fields()
                        .with_positions(f.translations.iter().copied())
                        .columns_of_unit_batches()?,
                )?;
            }
        }
        if self.physics {
            rec.send_columns(
                "floor/handle_force",
                index(),
                rerun::Arrows3D::update_fields()
                    .with_vectors(f.force_vectors.iter().copied())
                    .with_origins(f.force_origins.iter().copied())
                    .columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }

    /// Sends what is buffered and flushes the stream: call on every exit path.
    pub fn finish(&mut self) -> rerun::RecordingStreamResult<()> {
        self.flush_columns()?;
        let _ = self.rec.flush_blocking();
        Ok(())
    }
}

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
        self.rp.push(p3(&row.reference));
        if self.traced.last().is_none_or(|q| {
            (q[0] - p[0]).abs() + (q[1] - p[1]).abs() + (q[2] - p[2]).abs() > self.trace_spacing
        }) {
            self.traced.push(p);
            // Memory must not grow with the run: past the cap, keep every other point
            // and double the spacing.
            if self.traced.len() >= TRACE_CAP {
                let kept: Vec<[f32; 3]> = self.traced.iter().step_by(2).copied().collect();
                self.traced = kept;
                self.trace_spacing *= 2.0;
            }
        }
        if row.step.is_multiple_of(self.floor_every) {
            self.floor(row);
        }
        if self.steps.len() >= BATCH {
            self.flush_columns().map_err(io)?;
        }
        Ok(())
    }

    fn event(&mut self, event: &Event) -> std::io::Result<()> {
        let t = match event {
            Event::Start { time } | Event::End { time } => *time,
            Event::Reversal { time, .. }
            | Event::CvtSingular { time, .. }
            | Event::Singularity { time, .. }
            | Event::Skid { time, .. }
            | Event::Grip { time, .. } => *time,
            Event::FaultInjected { time, .. }
            | Event::FaultEnded { time, .. }
            | Event::Hold { time, .. }
            | Event::Resume { time }
            | Event::Switch { time, .. } => *time,
        };
        let level = match event {
            Event::Singularity { .. } => rerun::TextLogLevel::ERROR,
            Event::Skid { .. }
            | Event::CvtSingular { .. }
            | Event::FaultInjected { .. }
            | Event::Hold { .. } => rerun::TextLogLevel::WARN,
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

/// The default layout: task space and floor side by side, error and steering plots
/// under them, the event log beside.
pub fn blueprint(coordinates: &[&str], physics: bool) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, Horizontal, Spatial3DView, TextLogView, TimeSeriesView, Vertical,
    };
    // The views name the task coordinates they show.
    let named = coordinates.join(", ");
    let mut plots: Vec<rerun::blueprint::ContainerLike> = vec![
        TimeSeriesView::new(format!("Error dR ({named})"))
            .with_origin("plots/error")
            .into(),
        TimeSeriesView::new("Steering")
            .with_origin("plots/steering")
            .into(),
    ];
    if physics {
        plots.push(
            TimeSeriesView::new("Lateral slip")
                .with_origin("plots/slip")
                .into(),
        );
    }
    Blueprint::new(Vertical::new([
        Horizontal::new([
            Spatial3DView::new(format!("Task space ({named})"))
                .with_origin("task")
                .into(),
            Spatial3DView::new("Floor").with_origin("floor").into(),
        ])
        .into(),
        Horizontal::new(plots).into(),
        TextLogView::new("Events").with_origin("events").into(),
    ]))
}

/// Where a run's recording goes.
#[derive(Clone, Debug, Default)]
pub struct Sinks {
    /// Save to this `.rrd` (written as `NAME.partial.rrd` until the run completes).
    pub save: Option<std::path::PathBuf>,
    /// Spawn a viewer and stream to it.
    pub spawn: bool,
    /// Stream to a running viewer at this URL.
    pub connect: Option<String>,
    /// When the viewer cannot be spawned, warn and run on with the other sinks.
    pub viewer_optional: bool,
}

/// How to install a viewer, for the message when none is found.
pub const VIEWER_HINT: &str = "install a viewer of the same version with `pip install rerun-sdk==0.36.3` or `cargo install rerun-cli@0.36.3 --locked`, and make sure `rerun` is on PATH";

impl Sinks {
    pub fn any(&self) -> bool {
        self.save.is_some() || self.spawn || self.connect.is_some()
    }

    /// The file a run writes while it goes: `NAME.partial.rrd`.
    pub fn partial_path(&self) -> Option<std::path::PathBuf> {
        self.save.as_ref().map(|p| {
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            p.with_file_name(format!("{stem}.partial.rrd"))
        })
    }

    /// Opens the recording stream with every sink asked for, or says why not.
    pub fn open(
        &self,
        name: &str,
        blueprint: rerun::blueprint::Blueprint,
    ) -> Result<RecordingStream, String> {
        use rerun::sink::LogSink;
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        if let Some(path) = self.partial_path() {
            let file = rerun::sink::FileSink::new(&path)
                .map_err(|e| format!("--save {}: {e}", path.display()))?;
            sinks.push(Box::new(file));
        }
        if self.spawn {
            let opts = rerun::SpawnOptions::default();
            match rerun::spawn(&opts) {
                Ok(_) => {
                    let url = format!("rerun+http://{}/proxy", opts.connect_addr());
                    sinks.push(Box::new(rerun::sink::GrpcSink::new(url.parse().map_err(|e| format!("--spawn: {e}"))?)));
                }
                Err(e) if self.viewer_optional => eprintln!("warning: --spawn: could not start a Rerun viewer ({e}); running on without it; {VIEWER_HINT}"),
                Err(e) => return Err(format!("--spawn: could not start a Rerun viewer ({e}); {VIEWER_HINT} (or add --viewer-optional to run without it)")),
            }
        }
        if let Some(url) = &self.connect {
            let uri = url.parse().map_err(|e| format!("--connect {url}: not a Rerun viewer URL ({e}); the default is rerun+http://127.0.0.1:9876/proxy"))?;
            sinks.push(Box::new(rerun::sink::GrpcSink::new(uri)));
        }
        let rec = rerun::RecordingStreamBuilder::new("cobot")
            .recording_name(name)
            .with_default_blueprint(blueprint)
            .buffered()
            .map_err(|e| format!("recording: {e}"))?;
        rec.set_sink(Box::new(rerun::sink::MultiSink::new(sinks)));
        Ok(rec)
    }
}
