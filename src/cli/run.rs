//! `cobot run`.

use super::outputs::Progress;
use super::{RunArgs, EXIT_BAD_INPUT, EXIT_RUN_FAILED};
use cobot::plant::Physical;
use cobot::sim::{Background, CsvSink, Fanout, Metrics, PartialFile, RunError, Sink, Summary};
use cobot::world::Scenario;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

pub fn run(args: &RunArgs) -> ExitCode {
    let Some(figure) = &args.plot else {
        return run_only(args, None);
    };
    if let Err(e) = super::plot::check_figure_path(figure).and_then(|_| {
        super::check_outputs(
            &args.world,
            &[
                ("--csv", &args.csv),
                ("--save", &args.viewer.save),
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
    let mut scenery = cobot::figures::Scenery::default();
    let mut code = run_only(&with_csv, Some(&mut scenery));
    if csv.exists() {
        // A figure that cannot be drawn fails the command: the CSV stays.
        if let Err(e) = super::plot::write_figure(
            std::slice::from_ref(&csv),
            figure,
            None,
            Some(&args.world),
            &scenery,
        ) {
            eprintln!("--plot: {e}");
            code = ExitCode::from(EXIT_RUN_FAILED);
        } else if temporary {
            let _ = std::fs::remove_file(&csv);
        }
    }
    code
}

/// Runs the world; `scenery`, when asked, receives what its floor holds for
/// the figure.
fn run_only(args: &RunArgs, scenery: Option<&mut cobot::figures::Scenery>) -> ExitCode {
    let mut set = args.set.clone();
    super::with_plant(&mut set, args.plant.as_deref());
    if let Err(e) = super::check_outputs(
        &args.world,
        &[("--csv", &args.csv), ("--save", &args.viewer.save)],
    ) {
        eprintln!("{e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let world = match super::load_checked(&args.world, &set) {
        Ok(w) => w,
        Err(code) => return code,
    };
    let scenario = match world.build() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if let Some(scenery) = scenery {
        *scenery = scenario.scenery();
    }
    if args.log_every == Some(0) {
        eprintln!("error: --log-every: must be at least 1 (got 0)");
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
                print!("{summary}");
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
                print!("{summary}");
            }
            ExitCode::from(if matches!(error, RunError::Interrupted { .. }) {
                130
            } else {
                EXIT_RUN_FAILED
            })
        }
    }
}

pub(super) enum Failure {
    Setup(String),
    Run {
        error: RunError,
        summary: Box<Summary>,
        kept: Vec<String>,
    },
}

pub(super) struct Context<'a> {
    pub(super) args: &'a RunArgs,
    pub(super) world: &'a cobot::world::World,
    pub(super) stop: &'a AtomicBool,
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
    let sinks = args.viewer.sinks();
    // A setup failure after the CSV was created leaves nothing behind (exit 2).
    type Csv<const N: usize, const C: usize> =
        Background<CsvSink<std::io::BufWriter<std::fs::File>>, N, C>;
    let discard_csv = |csv: &Option<(PartialFile, Csv<N, C>)>| {
        if let Some((file, _)) = csv {
            let _ = std::fs::remove_file(&file.partial);
        }
    };
    let mut recorder = if sinks.any() {
        let opened =
            cobot::record::open_run(s, ctx.world, &settings, None, &sinks).map_err(Failure::Setup);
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
