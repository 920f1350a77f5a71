//! What `cobot run` writes beside its summary: the recording (opened with the
//! world's own drawings: obstacles, fixtures, the person's intent, the settings
//! it ran with) and the progress bar.

use super::run::{Context, Failure};
use cobot::plant::Physical;
use cobot::record::RerunSink;
use cobot::sim::Sink;
use cobot::world::Scenario;
use std::time::Instant;

/// The run's settings, as recorded beside it.
fn settings_document(ctx: &Context, settings: &cobot::sim::SimSettings, physics: bool) -> String {
    let sets: Vec<String> = ctx
        .world
        .overrides
        .iter()
        .map(|(k, v)| format!("`{k}={v}`"))
        .collect();
    format!(
        "# cobot run\n\n- world: `{}`\n- plant: {}\n- dt: {} s, duration: {} s, log every {} steps\n- seed: {}\n- overrides: {}\n- cobot {}\n",
        ctx.world.file,
        if physics { "physics (rapier)" } else { "kinematic" },
        settings.dt,
        settings.duration,
        settings.log_every,
        ctx.world.spec.sim.seed,
        if sets.is_empty() { "none".to_string() } else { sets.join(", ") },
        env!("CARGO_PKG_VERSION")
    )
}

pub(super) fn open_recorder<A: Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    ctx: &Context,
    settings: &cobot::sim::SimSettings,
    sinks: &cobot::record::Sinks,
) -> Result<RerunSink<N, C>, Failure> {
    let columns = s.coordinates();
    let rec = sinks
        .open(
            &ctx.world.file,
            cobot::record::blueprint(&columns.coordinates, columns.physics, columns.human),
        )
        .map_err(Failure::Setup)?;
    let planned = s.planned();
    let doc = settings_document(ctx, settings, columns.physics);
    let mut sink = RerunSink::<N, C>::new(
        rec,
        &s.plant.arch,
        columns.physics,
        &planned,
        &ctx.world.text,
        &doc,
    )
    .map_err(|e| Failure::Setup(format!("recording: {e}")))?;
    if !s.obstacles().is_empty() {
        let outlines = cobot::plant::physics::Scene::outlines(s.obstacles(), 48);
        sink.draw_obstacles(&outlines)
            .map_err(|e| Failure::Setup(format!("recording: {e}")))?;
    }
    if let Some(f) = &s.fixtures {
        let (walls, guides) = f.outlines(0.01, (s.state.sp - 1.0, s.state.sp + 20.0));
        sink.draw_fixtures(&walls, &guides)
            .map_err(|e| Failure::Setup(format!("recording: {e}")))?;
    }
    if let Some(intent) = s.intent_trace() {
        sink.draw_person(&intent)
            .map_err(|e| Failure::Setup(format!("recording: {e}")))?;
    }
    Ok(sink)
}

/// A progress bar on stderr, shown only once a run has taken two seconds (and never
/// with `--quiet` or when stderr is not a terminal).
pub(super) struct Progress {
    pub(super) bar: indicatif::ProgressBar,
    start: Instant,
    quiet: bool,
    shown: bool,
}

impl Progress {
    pub(super) fn new(total: u64, quiet: bool) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(total),
            indicatif::ProgressDrawTarget::hidden(),
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} steps, {elapsed} elapsed, {eta} left",
        ) {
            bar.set_style(style);
        }
        Progress {
            bar,
            start: Instant::now(),
            quiet,
            shown: false,
        }
    }
}

impl<const N: usize, const C: usize> Sink<N, C> for Progress {
    fn row(&mut self, row: &cobot::sim::StepRow<N, C>) -> std::io::Result<()> {
        if row.step >= self.bar.position() + 4096 {
            if !self.shown && !self.quiet && self.start.elapsed().as_secs_f64() > 2.0 {
                self.bar
                    .set_draw_target(indicatif::ProgressDrawTarget::stderr_with_hz(4));
                self.shown = true;
            }
            self.bar.set_position(row.step);
        }
        Ok(())
    }
}
