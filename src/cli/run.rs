//! `cobot run`.

use super::{load_world, RunArgs, EXIT_BAD_INPUT, EXIT_RUN_FAILED};
use cobot::plant::Physical;
use cobot::record::RerunSink;
use cobot::sim::{Background, CsvSink, Fanout, Metrics, PartialFile, RunError, Sink, Summary};
use cobot::world::Scenario;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

pub fn run(args: &RunArgs) -> ExitCode {
    let Some(figure) = &args.plot else {
        return run_only(args);
    };
    if let Err(e) = super::plot::check_figure_path(figure).and_then(|_| {
        super::check_outputs(
            &args.world,
            &[
                ("--csv", &args.csv),
                ("--save", &args.save),
                ("--plot", &args.plot),
            ],
        )
    }) {
        eprintln!("{e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    // The figure is drawn from the run's CSV: a temporary one without --csv.
    let temporary = args.csv.is_none();
    let csv = args.csv.clone().unwrap_or_else(|| {
        figure.with_file_name(format!(
            "{}.csv",
            figure
                .file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default()
        ))
    });
    let with_csv = RunArgs {
        csv: Some(csv.clone()),
        plot: None,
        ..args.clone()
    };
    let mut code = run_only(&with_csv);
    if csv.exists() {
        // A figure that cannot be drawn fails the command: the CSV stays.
        if let Err(e) =
            super::plot::write_figure(std::slice::from_ref(&csv), figure, None, Some(&args.world))
        {
            eprintln!("--plot: {e}");
            code = ExitCode::from(EXIT_RUN_FAILED);
        } else if temporary {
            let _ = std::fs::remove_file(&csv);
        }
    }
    code
}

fn run_only(args: &RunArgs) -> ExitCode {
    let mut set = args.set.clone();
    if let Some(p) = &args.plant {
        set.push(("sim.plant".into(), format!("\"{p}\"")));
    }
    if let Err(e) =
        super::check_outputs(&args.world, &[("--csv", &args.csv), ("--save", &args.save)])
    {
        eprintln!("{e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let world = match load_world(&args.world, &set) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if let Some(w) = world.warnings_display() {
        eprintln!("{w}");
    }
    let scenario = match world.build() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if args.log_every == Some(0) {
        eprintln!("--log-every: must be at least 1");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second Ctrl-C while the first is handled falls through to the default.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let ctx = Context {
        args,
        world: &world,
        stop: &stop,
    };
    let outcome = cobot::each_scenario!(scenario, s => execute(&s, &ctx));
    match outcome {
        Ok(summary) => {
            if args.json {
                match serde_json::to_string(&summary) {
                    Ok(json) => println!("{json}"),
                    Err(e) => {
                        eprintln!("cobot run: the summary could not be written as JSON: {e}");
                        return ExitCode::from(EXIT_RUN_FAILED);
                    }
                }
            } else if !args.quiet {
                print!("{}", table(&summary));
            }
            ExitCode::SUCCESS
        }
        Err(Failure::Setup(msg)) => {
            eprintln!("{msg}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
        Err(Failure::Run {
            error,
            summary,
            kept,
        }) => {
            eprintln!("run failed: {error}");
            for k in kept {
                eprintln!("kept what was recorded up to the failure: {k}");
            }
            if args.json {
                match serde_json::to_string(&summary) {
                    Ok(json) => println!("{json}"),
                    Err(e) => {
                        eprintln!("cobot run: the summary could not be written as JSON: {e}");
                        return ExitCode::from(EXIT_RUN_FAILED);
                    }
                }
            } else if !args.quiet {
                print!("{}", table(&summary));
            }
            ExitCode::from(if matches!(error, RunError::Interrupted { .. }) {
                130
            } else {
                EXIT_RUN_FAILED
            })
        }
    }
}

enum Failure {
    Setup(String),
    Run {
        error: RunError,
        summary: Box<Summary>,
        kept: Vec<String>,
    },
}

struct Context<'a> {
    args: &'a RunArgs,
    world: &'a cobot::world::World,
    stop: &'a AtomicBool,
}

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

fn execute<A: Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    ctx: &Context,
) -> Result<Summary, Failure> {
    let (args, stop) = (ctx.args, ctx.stop);
    let mut settings = s.settings;
    if let Some(n) = args.log_every {
        settings.log_every = n;
    }
    let mut metrics = Metrics::new(s.metrics);
    let mut csv = match &args.csv {
        Some(path) => {
            let (file, w) = PartialFile::create(path).map_err(|e| {
                Failure::Setup(format!(
                    "--csv {}: cannot create the file: {e}",
                    path.display()
                ))
            })?;
            // The rows are formatted on a thread of their own.
            let sink = CsvSink::new(w, &s.coordinates())
                .and_then(Background::new)
                .map_err(|e| Failure::Setup(format!("--csv {}: {e}", path.display())))?;
            Some((file, sink))
        }
        None => None,
    };
    let sinks = cobot::record::Sinks {
        save: args.save.clone(),
        spawn: args.spawn,
        connect: args.connect.clone(),
        viewer_optional: args.viewer_optional,
    };
    // A setup failure after the CSV was created leaves nothing behind (exit 2).
    type Csv<const N: usize, const C: usize> =
        Background<CsvSink<std::io::BufWriter<std::fs::File>>, N, C>;
    let discard_csv = |csv: &Option<(PartialFile, Csv<N, C>)>| {
        if let Some((file, _)) = csv {
            let _ = std::fs::remove_file(&file.partial);
        }
    };
    let mut recorder = if sinks.any() {
        let opened = open_recorder(s, ctx, &settings, &sinks);
        // The recording is built on a thread of its own.
        match opened
            .and_then(|r| Background::new(r).map_err(|e| Failure::Setup(format!("recording: {e}"))))
        {
            Ok(r) => Some(r),
            Err(e) => {
                discard_csv(&csv);
                if let Some(partial) = sinks.partial_path() {
                    let _ = std::fs::remove_file(partial);
                }
                return Err(e);
            }
        }
    } else {
        None
    };
    let start = Instant::now();
    let total_steps = (settings.duration / settings.dt).round() as u64;
    let mut progress = Progress::new(total_steps, args.quiet);
    let result = {
        let mut sinks: Vec<&mut dyn Sink<N, C>> = vec![&mut metrics, &mut progress];
        if let Some((_, sink)) = csv.as_mut() {
            sinks.push(sink);
        }
        if let Some(r) = recorder.as_mut() {
            sinks.push(r);
        }
        let mut fan = Fanout(sinks);
        s.run(&settings, &mut fan, Some(stop))
    };
    progress.bar.finish_and_clear();
    // The recording is flushed on every exit path; it is renamed only when complete.
    let mut recording_kept = None;
    if let Some(r) = recorder.take() {
        let flushed = r.into_inner().and_then(|mut r| r.finish());
        if let (Some(partial), Some(target)) = (sinks.partial_path(), sinks.save.as_ref()) {
            if result.is_ok() && flushed.is_ok() {
                std::fs::rename(&partial, target)
                    .map_err(|e| Failure::Setup(format!("--save {}: {e}", target.display())))?;
            } else {
                recording_kept = Some(partial.display().to_string());
            }
        }
    }
    let summary = metrics.summary(start.elapsed().as_secs_f64());
    match result {
        Ok(_) => {
            if let Some((file, sink)) = csv {
                sink.into_inner()
                    .and_then(|csv| file.commit(csv.into_inner()))
                    .map_err(|e| Failure::Setup(format!("--csv {}: {e}", file.target.display())))?;
            }
            Ok(summary)
        }
        Err(error) => {
            let mut kept = Vec::new();
            if let Some((file, sink)) = csv {
                if let Ok(csv) = sink.into_inner() {
                    let _ = std::io::Write::flush(&mut csv.into_inner());
                }
                kept.push(file.partial.display().to_string());
            }
            kept.extend(recording_kept);
            Err(Failure::Run {
                error,
                summary: Box::new(summary),
                kept,
            })
        }
    }
}

fn open_recorder<A: Physical<N, C>, const N: usize, const C: usize>(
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
struct Progress {
    bar: indicatif::ProgressBar,
    start: Instant,
    quiet: bool,
    shown: bool,
}

impl Progress {
    fn new(total: u64, quiet: bool) -> Self {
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

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.3e}"))
        .unwrap_or_else(|| "never settled".into())
}

/// The end-of-run table.
pub fn table(s: &Summary) -> String {
    let mut out = String::new();
    let mut line = |k: &str, v: String| out.push_str(&format!("  {k:<34} {v}\n"));
    line("steps", s.steps.to_string());
    line("simulated time [s]", format!("{:.3}", s.simulated_time));
    line("pathlength travelled", format!("{:.4}", s.pathlength));
    line("wall time [s]", format!("{:.3}", s.wall_time));
    line("real-time factor", format!("{:.1}", s.real_time_factor));
    line("error at the end |dR|", format!("{:.3e}", s.final_error));
    // A fixture world follows no path: its fixtures' figures replace the settling.
    let [free, wall, guide] = s.fixture_time;
    if free + wall + guide > 0.0 {
        line(
            "time free / wall / guide [s]",
            format!("{free:.3} / {wall:.3} / {guide:.3}"),
        );
    } else {
        line(
            &format!("settling pathlength (|dR| < {:.0e})", s.settle_tolerance),
            s.settling_pathlength
                .map(|v| format!("{v:.4}"))
                .unwrap_or_else(|| "never settled".into()),
        );
        line(
            "largest |dR| after settling",
            opt(s.max_error_after_settling),
        );
        line(
            "rms distance to path after settling",
            opt(s.rms_distance_after_settling),
        );
    }
    line(
        "largest steering rate [rad/s]",
        match s.steering_rate_used {
            Some(u) => format!(
                "{:.3} ({:.0}% of the servo limit)",
                s.max_steering_rate,
                100.0 * u
            ),
            None => format!("{:.3}", s.max_steering_rate),
        },
    );
    line(
        "largest CVT disagreement",
        format!("{:.2e}", s.max_disagreement),
    );
    line("reversals", s.reversals.to_string());
    if s.faults_injected > 0 || s.holds > 0 {
        line(
            "faults injected / holds",
            format!(
                "{} / {} (held {:.3} s)",
                s.faults_injected, s.holds, s.hold_time
            ),
        );
    }
    if s.switches > 0 || s.max_penetration > 0.0 {
        line("fixture switches", s.switches.to_string());
        if let (Some(mean), Some(max)) = (s.mean_release_delay, s.max_release_delay) {
            line(
                "wall releases, delay mean / max [s]",
                format!("{}, {mean:.3} / {max:.3}", s.wall_releases),
            );
        }
        line(
            "deepest into a wall [m]",
            format!("{:.3e}", s.max_penetration),
        );
    }
    if s.max_slip > 0.0 || s.skids > 0 || s.max_constraint_force > 0.0 {
        line(
            "lateral slip rms / peak [m/s]",
            format!("{:.2e} / {:.2e}", s.rms_slip, s.max_slip),
        );
        line(
            "largest constraint force [N]",
            format!("{:.2}", s.max_constraint_force),
        );
        line(
            "skids (steps skidding)",
            format!("{} ({})", s.skids, s.skid_steps),
        );
        line(
            "kinetic energy at the end [J]",
            format!("{:.4}", s.final_kinetic_energy),
        );
        if let Some(r) = s.energy_residual {
            line(
                "work in / dissipated [J]",
                format!(
                    "{:.4} / {:.4} (residual {r:.1e})",
                    s.energy_work, s.energy_dissipated
                ),
            );
        }
        line(
            "person's work / least passivity margin [J]",
            format!("{:.4} / {:.3e}", s.human_work, s.min_passivity_margin),
        );
    }
    if let Some(p) = &s.person {
        line(
            "person: targets reached",
            format!(
                "{} of {}{}",
                p.reach_times.len(),
                p.targets,
                p.task_time
                    .map(|t| format!(", the last at {t:.3} s"))
                    .unwrap_or_default()
            ),
        );
        line(
            "person: work (positive) [J]",
            format!("{:.4} ({:.4})", p.work, p.positive_work),
        );
        line(
            "person: force integral [N s] / peak [N]",
            format!("{:.3} / {:.3}", p.force_integral, p.peak_force),
        );
        line(
            "person: force across the motion [N]",
            format!(
                "{:.3} mean ({:.3} N s)",
                p.mean_cross_force, p.cross_impulse
            ),
        );
        line(
            "person: path error rms / max [m]",
            format!("{:.3e} / {:.3e}", p.rms_path_error, p.max_path_error),
        );
        line(
            "person: lag behind intent rms / max [m]",
            format!("{:.3e} / {:.3e}", p.rms_intent_error, p.max_intent_error),
        );
    }
    if let Some(clearance) = s.min_clearance {
        line("contacts with obstacles", s.contacts.to_string());
        line(
            "largest contact force [N]",
            format!("{:.3}", s.max_contact_force),
        );
        line("least clearance [m]", format!("{clearance:.4}"));
    }
    if s.max_payload_swing > 0.0 {
        line(
            "largest payload swing [rad]",
            format!("{:.4}", s.max_payload_swing),
        );
    }
    if s.max_payload_slide > 0.0 {
        line(
            "payload slide on the deck [m]",
            format!("{:.4}", s.max_payload_slide),
        );
    }
    out
}
