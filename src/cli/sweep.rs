//! `cobot sweep`.

use super::{load_world, EXIT_BAD_INPUT, EXIT_RUN_FAILED};
use cobot::sweep::{cases, metric_values, prepare, run_all, Vary, METRICS};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// A world file, or the name of a bundled world.
    pub world: String,
    /// A field to vary (repeatable): `KEY=a:b:n` (a grid of n values),
    /// `KEY=uniform:a:b` or `KEY=normal:mean:sd` (drawn, with --samples).
    #[arg(long = "vary", value_name = "KEY=RANGE", required = true, value_parser = cobot::sweep::parse_vary)]
    pub vary: Vec<Vary>,
    /// Random cases per grid point, for uniform and normal ranges.
    #[arg(long)]
    pub samples: Option<usize>,
    /// Seed of the random cases.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Change a world field for every case: `--set sim.duration=5`.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = cobot::world::parse_override)]
    pub set: Vec<(String, String)>,
    /// The plant for every case: `physics` or `kinematic`.
    #[arg(long, value_parser = ["physics", "kinematic"])]
    pub plant: Option<String>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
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

// A case's result carries its summary also when it failed (what it reached).
#[allow(clippy::result_large_err)]
pub fn sweep(args: &SweepArgs) -> ExitCode {
    let bad = |msg: String| {
        eprintln!("{msg}");
        ExitCode::from(EXIT_BAD_INPUT)
    };
    let mut set = args.set.clone();
    if let Some(p) = &args.plant {
        set.push(("sim.plant".into(), format!("\"{p}\"")));
    }
    let list = match cases(&args.vary, args.samples, args.seed) {
        Ok(c) => c,
        Err(e) => return bad(e),
    };
    if let Err(e) = load_world(&args.world, &set) {
        return bad(e.to_string());
    }
    let scenarios = match prepare(|s| load_world(&args.world, s), &set, &list) {
        Ok(s) => s,
        Err(e) => return bad(e),
    };
    let threads = args.threads.unwrap_or(0);
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => return bad(format!("--threads: {e}")),
    };
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::with_draw_target(
            Some(list.len() as u64),
            indicatif::ProgressDrawTarget::stderr_with_hz(4),
        )
    };
    let outcomes =
        pool.install(|| run_all(&scenarios, args.save.as_ref().map(|_| 10), &|| bar.inc(1)));
    bar.finish_and_clear();
    let results: Vec<_> = outcomes.iter().map(|o| o.result.clone()).collect();
    let keys: Vec<&str> = args.vary.iter().map(|v| v.key()).collect();
    let header: Vec<String> = keys
        .iter()
        .map(|k| k.to_string())
        .chain(METRICS.iter().map(|m| m.to_string()))
        .collect();
    let rows: Vec<Vec<String>> = list
        .iter()
        .zip(&results)
        .map(|(case, r)| {
            case.iter()
                .map(|(_, v)| format!("{v}"))
                .chain(metric_values(r))
                .collect()
        })
        .collect();
    if let Some(path) = &args.csv {
        let written = (|| -> std::io::Result<()> {
            let (file, mut w) = cobot::sim::PartialFile::create(path)?;
            writeln!(w, "{}", header.join(","))?;
            for r in &rows {
                writeln!(w, "{}", r.join(","))?;
            }
            file.commit(w)
        })();
        if let Err(e) = written {
            eprintln!("--csv {}: {e}", path.display());
            return ExitCode::from(EXIT_RUN_FAILED);
        }
    }
    if let Some(path) = &args.save {
        if let Err(e) = save_recording(path, &list, &outcomes, &scenarios[0]) {
            eprintln!("--save {}: {e}", path.display());
            return ExitCode::from(EXIT_RUN_FAILED);
        }
    }
    if !args.quiet {
        let widths: Vec<usize> = (0..header.len())
            .map(|j| {
                rows.iter()
                    .map(|r| short(&r[j]).len())
                    .chain([header[j].len()])
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let line = |cells: Vec<String>| {
            cells
                .iter()
                .zip(&widths)
                .map(|(c, w)| format!("{c:>w$}"))
                .collect::<Vec<_>>()
                .join("  ")
        };
        println!("{}", line(header.clone()));
        for r in &rows {
            println!("{}", line(r.iter().map(|c| short(c)).collect()));
        }
    }
    for (case, r) in list.iter().zip(&results) {
        if let Err((e, _)) = r {
            eprintln!(
                "case {}: run failed: {e}",
                case.iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    ExitCode::SUCCESS
}

/// Numbers to four significant digits for the table (the CSV keeps them exact).
fn short(cell: &str) -> String {
    match cell.parse::<f64>() {
        Ok(v) if cell.contains('.') || cell.contains('e') => format!("{v:.4e}"),
        _ => cell.to_string(),
    }
}

/// The sweep's recording: `sweep/planned` and `sweep/cases/<i>` (static strips in
/// task space), and on the `case` timeline `params/<key>` and `metrics/<name>`.
fn save_recording(
    path: &std::path::Path,
    list: &[Vec<(String, f64)>],
    outcomes: &[cobot::sweep::Outcome],
    first: &cobot::world::AnyScenario,
) -> Result<(), String> {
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
    let e = |x: rerun::RecordingStreamError| x.to_string();
    rec.set_log_time_enabled(false);
    let planned = first.planned_points();
    rec.log_static(
        "sweep/planned",
        &rerun::LineStrips3D::new([planned]).with_colors([rerun::Color::from_rgb(120, 120, 120)]),
    )
    .map_err(e)?;
    for (i, (case, o)) in list.iter().zip(outcomes).enumerate() {
        let label = case
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(", ");
        rec.log_static(
            format!("sweep/cases/{i}"),
            &rerun::LineStrips3D::new([o.traced.clone()]).with_labels([label]),
        )
        .map_err(e)?;
        rec.set_time_sequence("case", i as i64);
        for (k, v) in case {
            rec.log(format!("params/{k}"), &rerun::Scalars::single(*v))
                .map_err(e)?;
        }
        let s = match &o.result {
            Ok(s) => s,
            Err((_, s)) => s,
        };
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
    }
    rec.flush_blocking().map_err(|x| x.to_string())?;
    drop(rec);
    if let Some(partial) = sinks.partial_path() {
        std::fs::rename(&partial, path).map_err(|x| x.to_string())?;
    }
    Ok(())
}
