//! `cobot run`.

use super::{load_world, RunArgs, EXIT_BAD_INPUT, EXIT_RUN_FAILED};
use crate::cobot::Architecture;
use crate::sim::{CsvSink, Fanout, Metrics, PartialFile, RunError, Sink, Summary};
use crate::world::{AnyScenario, Scenario};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

pub fn run(args: &RunArgs) -> ExitCode {
    let mut set = args.set.clone();
    if let Some(p) = &args.plant {
        set.push(("sim.plant".into(), format!("\"{p}\"")));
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
    let outcome = match scenario {
        AnyScenario::Jib(s) => execute(&s, args, &stop),
        AnyScenario::Scooter(s) => execute(&s, args, &stop),
        AnyScenario::Unicycle(s) => execute(&s, args, &stop),
    };
    match outcome {
        Ok(summary) => {
            if args.json {
                println!("{}", serde_json::to_string(&summary).unwrap_or_default());
            } else if !args.quiet {
                print!("{}", table(&summary));
            }
            ExitCode::SUCCESS
        }
        Err(Failure::Setup(msg)) => {
            eprintln!("{msg}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
        Err(Failure::Run { error, summary, kept }) => {
            eprintln!("run failed: {error}");
            for k in kept {
                eprintln!("kept what was recorded up to the failure: {k}");
            }
            if args.json {
                println!("{}", serde_json::to_string(&summary).unwrap_or_default());
            } else if !args.quiet {
                print!("{}", table(&summary));
            }
            ExitCode::from(if matches!(error, RunError::Interrupted { .. }) { 130 } else { EXIT_RUN_FAILED })
        }
    }
}

enum Failure {
    Setup(String),
    Run { error: RunError, summary: Summary, kept: Vec<String> },
}

fn execute<A: Architecture<N, C>, const N: usize, const C: usize>(s: &Scenario<A, N, C>, args: &RunArgs, stop: &AtomicBool) -> Result<Summary, Failure> {
    let mut settings = s.settings;
    if let Some(n) = args.log_every {
        settings.log_every = n;
    }
    let mut metrics = Metrics::new(s.metrics);
    let mut csv = match &args.csv {
        Some(path) => {
            let (file, w) = PartialFile::create(path).map_err(|e| Failure::Setup(format!("--csv {}: cannot create the file: {e}", path.display())))?;
            let sink = CsvSink::new(w, &s.coordinates()).map_err(|e| Failure::Setup(format!("--csv {}: {e}", path.display())))?;
            Some((file, sink))
        }
        None => None,
    };
    let start = Instant::now();
    let total_steps = (settings.duration / settings.dt).round() as u64;
    let mut progress = Progress::new(total_steps, args.quiet);
    let result = {
        let mut sinks: Vec<&mut dyn Sink<N, C>> = vec![&mut metrics, &mut progress];
        if let Some((_, sink)) = csv.as_mut() {
            sinks.push(sink);
        }
        let mut fan = Fanout(sinks);
        s.run(&settings, &mut fan, Some(stop))
    };
    progress.bar.finish_and_clear();
    let summary = metrics.summary(start.elapsed().as_secs_f64());
    match result {
        Ok(_) => {
            if let Some((file, sink)) = csv {
                file.commit(sink.into_inner()).map_err(|e| Failure::Setup(format!("--csv {}: {e}", file.target.display())))?;
            }
            Ok(summary)
        }
        Err(error) => {
            let mut kept = Vec::new();
            if let Some((file, sink)) = csv {
                let mut w = sink.into_inner();
                let _ = std::io::Write::flush(&mut w);
                kept.push(file.partial.display().to_string());
            }
            Err(Failure::Run { error, summary, kept })
        }
    }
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
        let bar = indicatif::ProgressBar::with_draw_target(Some(total), indicatif::ProgressDrawTarget::hidden());
        if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps, {elapsed} elapsed, {eta} left") {
            bar.set_style(style);
        }
        Progress { bar, start: Instant::now(), quiet, shown: false }
    }
}

impl<const N: usize, const C: usize> Sink<N, C> for Progress {
    fn row(&mut self, row: &crate::sim::StepRow<N, C>) -> std::io::Result<()> {
        if row.step >= self.bar.position() + 4096 {
            if !self.shown && !self.quiet && self.start.elapsed().as_secs_f64() > 2.0 {
                self.bar.set_draw_target(indicatif::ProgressDrawTarget::stderr_with_hz(4));
                self.shown = true;
            }
            self.bar.set_position(row.step);
        }
        Ok(())
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.3e}")).unwrap_or_else(|| "never settled".into())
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
    line(&format!("settling pathlength (|dR| < {:.0e})", s.settle_tolerance), s.settling_pathlength.map(|v| format!("{v:.4}")).unwrap_or_else(|| "never settled".into()));
    line("largest |dR| after settling", opt(s.max_error_after_settling));
    line("rms distance to path after settling", opt(s.rms_distance_after_settling));
    line("largest steering rate [rad/s]", format!("{:.3}", s.max_steering_rate));
    line("largest CVT disagreement", format!("{:.2e}", s.max_disagreement));
    line("reversals", s.reversals.to_string());
    if s.max_slip > 0.0 || s.skids > 0 || s.max_constraint_force > 0.0 {
        line("lateral slip rms / peak [m/s]", format!("{:.2e} / {:.2e}", s.rms_slip, s.max_slip));
        line("largest constraint force [N]", format!("{:.2}", s.max_constraint_force));
        line("skids (steps skidding)", format!("{} ({})", s.skids, s.skid_steps));
        line("kinetic energy at the end [J]", format!("{:.4}", s.final_kinetic_energy));
    }
    out
}
