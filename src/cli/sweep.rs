//! `cobot sweep` and `cobot merge`.

use super::{RunArgs, EXIT_BAD_INPUT, EXIT_RUN_FAILED, PLANTS};
use cobot::record::rerun;
use cobot::sweep::table;
use cobot::sweep::{Design, Outcome, Sampling, Shard, Status, Sweep, Vary};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// A world file, or the name of a bundled world.
    pub world: String,
    /// A field to vary (repeatable): `KEY=a:b:n` (n evenly spaced values),
    /// `KEY=log:a:b:n` (n log-spaced values), `KEY=[a, b, c]` (the values listed),
    /// `KEY=uniform:a:b` or `KEY=normal:mean:sd` (drawn, with --samples).
    #[arg(long = "vary", value_name = "KEY=RANGE", required = true, value_parser = cobot::sweep::parse_vary)]
    pub vary: Vec<Vary>,
    /// Random cases per grid point, for uniform and normal ranges.
    #[arg(long)]
    pub samples: Option<u64>,
    /// How random ranges are drawn: `random` (independent draws) or `lhs` (a Latin
    /// hypercube over the samples of each grid point).
    #[arg(long, value_enum, default_value_t = Sampling::Random)]
    pub design: Sampling,
    /// Seed of the random cases.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Change a world field for every case: `--set sim.duration=5`.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = cobot::world::parse_override)]
    pub set: Vec<(String, String)>,
    /// The plant for every case: `physics` or `kinematic`.
    #[arg(long, value_parser = PLANTS)]
    pub plant: Option<String>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run only shard K of N (K from 0): the cases whose index is K modulo N. The
    /// CSV then holds those rows; `cobot merge` joins all N into the whole sweep's CSV.
    #[arg(long, value_name = "K/N", value_parser = cobot::sweep::parse_shard)]
    pub shard: Option<Shard>,
    /// Run case I alone, as `cobot run` would (with --csv, its per-step rows; with
    /// --save, its recording).
    #[arg(long, value_name = "I", conflicts_with = "shard")]
    pub case: Option<u64>,
    /// Print each case's `cobot run` command line (of the shard, or of --case) and
    /// run nothing.
    #[arg(long)]
    pub print_sets: bool,
    /// With --case: print the run's summary as JSON.
    #[arg(long, requires = "case")]
    pub json: bool,
    /// Write the table as CSV (written as FILE.partial until the sweep completes).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Save a Rerun recording: the metrics against the cases, and every case's
    /// traced path over the planned path.
    #[arg(long, value_name = "FILE.rrd")]
    pub save: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn sweep(args: &SweepArgs) -> ExitCode {
    let bad = |msg: String| {
        eprintln!("{msg}");
        ExitCode::from(EXIT_BAD_INPUT)
    };
    let mut set = args.set.clone();
    super::with_plant(&mut set, args.plant.as_deref());
    let design = match Design::new(args.vary.clone(), args.samples, args.seed, args.design) {
        Ok(d) => d,
        Err(e) => return bad(e),
    };
    if let Err(e) =
        super::check_outputs(&args.world, &[("--csv", &args.csv), ("--save", &args.save)])
    {
        return bad(e);
    }
    if let Some(n) = args.threads {
        if n == 0 || n > 1024 {
            return bad(format!("--threads {n}: give 1 to 1024 worker threads"));
        }
    }
    let sweep = match Sweep::new(&args.world, set, design) {
        Ok(s) => s,
        Err(e) => return bad(e),
    };
    if let Some(w) = sweep.world.warnings_display() {
        if !args.quiet {
            eprintln!("{w}");
        }
    }
    let cases = sweep.design.len();
    if let Some(i) = args.case {
        if i >= cases {
            return bad(format!(
                "--case {i}: the sweep has {cases} cases (0 to {})",
                cases - 1
            ));
        }
    }
    if args.print_sets {
        let print = |i: u64| {
            println!(
                "case {i}: {}",
                sweep.command_line(&args.world, &sweep.design.case(i))
            )
        };
        match (args.case, args.shard) {
            (Some(i), _) => print(i),
            (None, shard) => {
                let shard = shard.unwrap_or(Shard::ALL);
                for j in 0..shard.len(cases) {
                    print(shard.case(j));
                }
            }
        }
        return ExitCode::SUCCESS;
    }
    if let Some(i) = args.case {
        let run = RunArgs {
            world: args.world.clone(),
            set: sweep.case_set(&sweep.design.case(i)),
            csv: args.csv.clone(),
            json: args.json,
            plot: None,
            quiet: args.quiet,
            plant: None,
            log_every: None,
            viewer: super::ViewerArgs {
                save: args.save.clone(),
                ..Default::default()
            },
        };
        return super::run::run(&run);
    }
    run_cases(args, &sweep)
}

/// Failures of one kind: how many, and the first.
struct Group {
    count: u64,
    first: u64,
    message: String,
}

fn run_cases(args: &SweepArgs, sweep: &Sweep) -> ExitCode {
    let shard = args.shard.unwrap_or(Shard::ALL);
    let total = shard.len(sweep.design.len());
    // Every output is opened before the first case runs.
    let mut csv = match &args.csv {
        Some(path) => match cobot::sim::PartialFile::create(path) {
            Ok(f) => Some(f),
            Err(e) => {
                eprintln!("--csv {}: {e}", path.display());
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        },
        None => None,
    };
    let mut recording = match &args.save {
        Some(path) => match SweepRecording::open(path, sweep) {
            Ok(r) => Some(r),
            Err(e) => {
                if let Some((f, w)) = csv.take() {
                    drop(w);
                    let _ = std::fs::remove_file(&f.partial);
                }
                eprintln!("--save {}: {e}", path.display());
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        },
        None => None,
    };
    // The terminal's table leaves out the identity the CSV's rows open with.
    let identity = table::identity(sweep, args.shard);
    let header: Vec<String> = table::columns(sweep, args.shard)
        .split(',')
        .skip(identity.len())
        .map(str::to_string)
        .collect();
    let widths: Vec<usize> = header.iter().map(|h| h.len().max(11)).collect();
    let mut stdout = std::io::stdout().lock();
    let line = |cells: &[String]| {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{:>w$}", short(c)))
            .collect::<Vec<_>>()
            .join("  ")
    };
    let mut failures: BTreeMap<&'static str, Group> = BTreeMap::new();
    let result = (|| -> std::io::Result<()> {
        if let Some((_, w)) = csv.as_mut() {
            writeln!(w, "{}", table::columns(sweep, args.shard))?;
        }
        if !args.quiet {
            writeln!(stdout, "{}", line(&header))?;
        }
        let bar = if args.quiet {
            indicatif::ProgressBar::hidden()
        } else {
            indicatif::ProgressBar::with_draw_target(
                Some(total),
                indicatif::ProgressDrawTarget::stderr_with_hz(4),
            )
            .with_style(
                indicatif::ProgressStyle::with_template("{pos}/{len} cases  {per_sec}  {eta} left")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            )
        };
        let threads = args
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let mut on_case = |i: u64, values: &[f64], o: Outcome| -> std::io::Result<()> {
            let cells = table::row(&identity, i, values, &o);
            if let Some((_, w)) = csv.as_mut() {
                writeln!(w, "{}", cells.join(","))?;
            }
            if !args.quiet {
                bar.suspend(|| writeln!(stdout, "{}", line(&cells[identity.len()..])))?;
            }
            if let Some(r) = recording.as_mut() {
                r.case(i, sweep, values, &o)
                    .map_err(std::io::Error::other)?;
            }
            let failed = match o.status {
                Status::Ok => None,
                Status::Failed { kind, message } => Some((kind, message)),
                Status::Rejected { message } => Some(("rejected", message)),
            };
            if let Some((kind, message)) = failed {
                failures
                    .entry(kind)
                    .and_modify(|g| g.count += 1)
                    .or_insert(Group {
                        count: 1,
                        first: i,
                        message,
                    });
            }
            Ok(())
        };
        sweep.run(
            shard,
            threads,
            args.save.as_ref().map(|_| 10),
            &mut on_case,
            &|| bar.inc(1),
        )?;
        bar.finish_and_clear();
        Ok(())
    })();
    if let Err(e) = result {
        eprintln!("sweep stopped: {e}");
        if let Some((f, _)) = &csv {
            eprintln!("kept the rows written so far: {}", f.partial.display());
        }
        return ExitCode::from(EXIT_RUN_FAILED);
    }
    if let (Some(path), Some((f, w))) = (&args.csv, csv) {
        if let Err(e) = f.commit(w) {
            eprintln!("--csv {}: {e}", path.display());
            return ExitCode::from(EXIT_RUN_FAILED);
        }
    }
    if let (Some(path), Some(r)) = (&args.save, recording) {
        if let Err(e) = r.finish() {
            eprintln!("--save {}: {e}", path.display());
            return ExitCode::from(EXIT_RUN_FAILED);
        }
    }
    if !failures.is_empty() {
        let n: u64 = failures.values().map(|g| g.count).sum();
        eprintln!("{n} of {total} cases did not run to their end:");
        for (kind, g) in &failures {
            eprintln!(
                "  {kind}: {} case{} (first: case {}, {})",
                g.count,
                if g.count == 1 { "" } else { "s" },
                g.first,
                sweep.describe(&sweep.design.case(g.first))
            );
            eprintln!(
                "    {}",
                g.message.lines().collect::<Vec<_>>().join("\n    ")
            );
        }
        eprintln!("replay one with `cobot sweep ... --case I` (or --print-sets)");
    }
    ExitCode::SUCCESS
}

/// `cobot merge OUT.csv SHARD.csv...`.
pub fn merge(out: &Path, shards: &[PathBuf]) -> ExitCode {
    match table::merge(out, shards) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

/// Numbers to four significant digits for the table (the CSV keeps them exact).
fn short(cell: &str) -> String {
    match cell.parse::<f64>() {
        Ok(v) if cell.contains('.') || cell.contains('e') => format!("{v:.4e}"),
        _ => cell.to_string(),
    }
}

/// The sweep's recording, written case by case: `sweep/planned` and
/// `sweep/cases/<i>` (static strips in task space), and on the `case` timeline
/// `params/<key>` and `metrics/<name>`.
struct SweepRecording {
    rec: rerun::RecordingStream,
    sinks: cobot::record::Sinks,
    path: PathBuf,
}

impl SweepRecording {
    fn open(path: &Path, sweep: &Sweep) -> Result<Self, String> {
        use rerun::blueprint::{Blueprint, Horizontal, Spatial3DView, TimeSeriesView};
        let bp = Blueprint::new(Horizontal::new([
            Spatial3DView::new("Traced paths")
                .with_origin("sweep")
                .into(),
            TimeSeriesView::new("Metrics by case")
                .with_origin("metrics")
                .into(),
            TimeSeriesView::new("Varied values")
                .with_origin("params")
                .into(),
        ]));
        let sinks = cobot::record::Sinks {
            save: Some(path.to_path_buf()),
            ..Default::default()
        };
        let rec = sinks.open("cobot sweep", bp)?;
        rec.set_log_time_enabled(false);
        let first = sweep.scenario(&sweep.design.case(0))?;
        rec.log_static(
            "sweep/planned",
            &rerun::LineStrips3D::new([first.planned_points()])
                .with_colors([rerun::Color::from_rgb(120, 120, 120)]),
        )
        .map_err(|x| x.to_string())?;
        Ok(SweepRecording {
            rec,
            sinks,
            path: path.to_path_buf(),
        })
    }

    fn case(&mut self, i: u64, sweep: &Sweep, values: &[f64], o: &Outcome) -> Result<(), String> {
        let e = |x: rerun::RecordingStreamError| x.to_string();
        let rec = &self.rec;
        rec.log_static(
            format!("sweep/cases/{i}"),
            &rerun::LineStrips3D::new([o.traced.clone()]).with_labels([sweep.describe(values)]),
        )
        .map_err(e)?;
        rec.set_time_sequence("case", i as i64);
        for (k, v) in sweep.design.keys().zip(values) {
            rec.log(format!("params/{k}"), &rerun::Scalars::single(*v))
                .map_err(e)?;
        }
        let Some(s) = &o.summary else { return Ok(()) };
        let metrics = [
            ("final_error", Some(s.final_error)),
            ("rms_distance_after_settling", s.rms_distance_after_settling),
            (
                "max_planar_distance_after_settling",
                s.max_planar_distance_after_settling,
            ),
            ("max_slip", Some(s.max_slip)),
            ("max_steering_rate", Some(s.max_steering_rate)),
        ];
        for (name, v) in metrics {
            if let Some(v) = v {
                rec.log(format!("metrics/{name}"), &rerun::Scalars::single(v))
                    .map_err(e)?;
            }
        }
        Ok(())
    }

    fn finish(self) -> Result<(), String> {
        self.rec.flush_blocking().map_err(|x| x.to_string())?;
        drop(self.rec);
        if let Some(partial) = self.sinks.partial_path() {
            std::fs::rename(&partial, &self.path).map_err(|x| x.to_string())?;
        }
        Ok(())
    }
}
