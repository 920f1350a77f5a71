//! `cobot sweep`.

use super::{load_world, EXIT_BAD_INPUT, EXIT_RUN_FAILED};
use crate::sweep::{cases, metric_values, prepare, run_all, Vary, METRICS};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// A world file, or the name of a bundled world.
    pub world: String,
    /// A field to vary (repeatable): `KEY=a:b:n` (a grid of n values),
    /// `KEY=uniform:a:b` or `KEY=normal:mean:sd` (drawn, with --samples).
    #[arg(long = "vary", value_name = "KEY=RANGE", required = true, value_parser = crate::sweep::parse_vary)]
    pub vary: Vec<Vary>,
    /// Random cases per grid point, for uniform and normal ranges.
    #[arg(long)]
    pub samples: Option<usize>,
    /// Seed of the random cases.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Change a world field for every case: `--set sim.duration=5`.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = crate::world::parse_override)]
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
    let bar = if args.quiet { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::with_draw_target(Some(list.len() as u64), indicatif::ProgressDrawTarget::stderr_with_hz(4)) };
    let results = pool.install(|| run_all(&scenarios, &|| bar.inc(1)));
    bar.finish_and_clear();
    let keys: Vec<&str> = args.vary.iter().map(|v| v.key()).collect();
    let header: Vec<String> = keys.iter().map(|k| k.to_string()).chain(METRICS.iter().map(|m| m.to_string())).collect();
    let rows: Vec<Vec<String>> = list.iter().zip(&results).map(|(case, r)| case.iter().map(|(_, v)| format!("{v}")).chain(metric_values(r)).collect()).collect();
    if let Some(path) = &args.csv {
        let written = (|| -> std::io::Result<()> {
            let (file, mut w) = crate::sim::PartialFile::create(path)?;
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
    if !args.quiet {
        let widths: Vec<usize> = (0..header.len()).map(|j| rows.iter().map(|r| short(&r[j]).len()).chain([header[j].len()]).max().unwrap_or(0)).collect();
        let line = |cells: Vec<String>| cells.iter().zip(&widths).map(|(c, w)| format!("{c:>w$}")).collect::<Vec<_>>().join("  ");
        println!("{}", line(header.clone()));
        for r in &rows {
            println!("{}", line(r.iter().map(|c| short(c)).collect()));
        }
    }
    for (case, r) in list.iter().zip(&results) {
        if let Err((e, _)) = r {
            eprintln!("case {}: run failed: {e}", case.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(", "));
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
