//! Every bundled world on each plant, run as a user runs it.
//!
//! Golden outputs: each run's exit code, row count and the hash of its CSV's
//! bytes, against `tests/golden/outputs.tsv`. A change that should not move a
//! number (a restructuring, a speed-up) must leave this file as it is; a change
//! that should (the physics, a new column) regenerates it with
//! `COBOT_BLESS=1 cargo test --release --test suite golden` and says in its
//! commit which worlds moved and by how much.
//!
//! Invariants: on every run, every row as wide as its header and every value
//! finite, `cobot plot` reads the CSV, the energy ledger closes within its bound
//! with no negative dissipation, the passivity margin within its bound, and the
//! same bytes from a second run (docs/physics.md, "Invariants").

use crate::common;
use crate::common::cli::{cobot, text, tmp};
use std::fmt::Write as _;
use std::sync::OnceLock;

const GOLDEN: &str = "tests/golden/outputs.tsv";
const PLANTS: [&str; 2] = ["kinematic", "physics"];

/// FNV-1a, 64 bits: a hash that is the same on every machine and toolchain.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// One world's run on one plant.
struct Run {
    world: &'static str,
    plant: &'static str,
    code: i32,
    /// The CSV's bytes (the `.partial` file of a failed run), none where the
    /// plant refused the world.
    csv: Option<Vec<u8>>,
    /// The `--json` summary of a run that completed.
    summary: Option<serde_json::Value>,
    output: String,
}

fn run(world: &'static str, plant: &'static str) -> Run {
    let csv = tmp(&format!("golden-{world}-{plant}.csv"));
    let partial = csv.with_extension("csv.partial");
    let _ = std::fs::remove_file(&csv);
    let _ = std::fs::remove_file(&partial);
    let file = format!("worlds/{world}.toml");
    let o = cobot(&[
        "run",
        &file,
        "--plant",
        plant,
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]);
    let code = o.status.code().expect("cobot exited by a signal");
    let bytes = std::fs::read(&csv)
        .or_else(|_| std::fs::read(&partial))
        .ok();
    let _ = std::fs::remove_file(&csv);
    let _ = std::fs::remove_file(&partial);
    Run {
        world,
        plant,
        code,
        csv: bytes,
        summary: serde_json::from_slice(&o.stdout).ok(),
        output: text(&o),
    }
}

/// Every bundled world on each plant, run once for all the tests here.
fn runs() -> &'static [Run] {
    static RUNS: OnceLock<Vec<Run>> = OnceLock::new();
    RUNS.get_or_init(|| {
        cobot::world::bundled::WORLDS
            .iter()
            .flat_map(|(w, _)| PLANTS.map(|p| run(w, p)))
            .collect()
    })
}

/// `world plant exit rows hash`, where a run the plant refuses (exit 2) has no
/// CSV (`-` for its rows and hash).
fn line(r: &Run) -> String {
    let (rows, hash) = match &r.csv {
        Some(b) => (
            b.iter()
                .filter(|&&c| c == b'\n')
                .count()
                .saturating_sub(1)
                .to_string(),
            format!("{:016x}", fnv1a(b)),
        ),
        None => ("-".into(), "-".into()),
    };
    format!("{}\t{}\t{}\t{rows}\t{hash}", r.world, r.plant, r.code)
}

#[test]
fn fnv1a_matches_its_published_vectors() {
    assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(fnv1a(b"foobar"), 0x8594_4171_f739_67e8);
}

#[test]
fn every_bundled_world_gives_its_golden_csv_on_each_plant() {
    let mut now = String::from("# world\tplant\texit\trows\tfnv1a64 of the CSV\n");
    for r in runs() {
        writeln!(now, "{}", line(r)).unwrap();
    }
    if std::env::var_os("COBOT_BLESS").is_some() {
        std::fs::create_dir_all("tests/golden").unwrap();
        std::fs::write(GOLDEN, &now).unwrap();
        return;
    }
    let golden = std::fs::read_to_string(GOLDEN).expect("tests/golden/outputs.tsv");
    let moved: Vec<String> = golden
        .lines()
        .zip(now.lines())
        .filter(|(g, n)| g != n)
        .map(|(g, n)| format!("  was {g}\n  now {n}"))
        .collect();
    assert!(
        moved.is_empty() && golden.lines().count() == now.lines().count(),
        "{} of {} golden outputs moved:\n{}",
        moved.len(),
        now.lines().count() - 1,
        moved.join("\n")
    );
}

/// The bounds the invariants hold every run to (docs/physics.md, "Invariants").
/// The energy ledger's residual, `(work - kinetic energy - dissipated) / work`.
const RESIDUAL_BOUND: f64 = 1e-3;

/// The worst chatter of a run's commanded steering rates (common::chatter, the
/// measure the fuzz suite holds its runs to): the column's name, the share of
/// its changes that alternate in sign, its 95th-percentile change (rad/s), and
/// when four changes in a row first alternated (s; NaN if never).
fn chatter(csv: &str) -> Option<(String, common::chatter::Chatter)> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    // A row of another width is reported apart (`broken`); chatter reads none.
    if rows.iter().any(|r| r.len() != header.len()) {
        return None;
    }
    let pick = |keep: &dyn Fn(&str) -> bool| -> Vec<usize> {
        (0..header.len()).filter(|&j| keep(header[j])).collect()
    };
    // A change of mode or fixture, a skid or a contact, a stop starting or ending.
    let marked = pick(&|h| ["mode", "fixture", "contact"].contains(&h) || h.starts_with("skid_"));
    let stop = pick(&|h| h == "stop_force");
    let rate = pick(&|h| h.starts_with("phi_rate_") && !h.starts_with("phi_rate_measured"));
    let t = header.iter().position(|h| *h == "t")?;
    let time: Vec<f64> = rows.iter().map(|r| r[t]).collect();
    let rates: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| rate.iter().map(|&j| r[j]).collect())
        .collect();
    let marks: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| {
            marked
                .iter()
                .map(|&j| r[j])
                .chain(stop.iter().map(|&j| f64::from(u8::from(r[j] > 0.0))))
                .collect()
        })
        .collect();
    let w = common::chatter::worst(&time, &rates, &marks)?;
    Some((header[rate[w.column]].to_string(), w))
}

/// What breaks an invariant in one run, in words.
fn broken(r: &Run) -> Vec<String> {
    let mut out = Vec::new();
    let Some(csv) = &r.csv else {
        if r.code != 2 {
            out.push(format!("exit {} and no CSV: {}", r.code, r.output));
        }
        return out;
    };
    let text = String::from_utf8_lossy(csv);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    for (k, l) in lines.enumerate() {
        let cells: Vec<&str> = l.split(',').collect();
        if cells.len() != header.len() {
            out.push(format!(
                "line {}: {} cells under {} names",
                k + 2,
                cells.len(),
                header.len()
            ));
            break;
        }
        if let Some(j) = cells
            .iter()
            .position(|c| !c.parse::<f64>().is_ok_and(f64::is_finite))
        {
            out.push(format!("line {}: {} = {}", k + 2, header[j], cells[j]));
            break;
        }
    }
    if let Some((column, w)) = chatter(&text) {
        if w.breaks() {
            out.push(format!("chatter on {column}: {:.3} of its changes alternate in sign and its 95th-percentile change is {:.3} rad/s (alternating from t = {:.3} s)", w.share, w.p95, w.from));
        }
    }
    if r.code != 0 {
        out.push(format!("exit {}: {}", r.code, r.output));
        return out;
    }
    let Some(s) = &r.summary else {
        out.push(format!("no JSON summary: {}", r.output));
        return out;
    };
    let num = |k: &str| s[k].as_f64();
    // A residual is there wherever work was done (JSON writes a NaN as null).
    let worked = num("energy_work").is_some_and(|w| w.abs() > 1e-12);
    match num("energy_residual") {
        Some(residual) if residual.abs() <= RESIDUAL_BOUND => {}
        None if !worked => {}
        residual => out.push(format!(
            "energy residual {residual:?} beyond {RESIDUAL_BOUND:e}"
        )),
    }
    if let Some(d) = num("energy_dissipated") {
        if d < 0.0 {
            out.push(format!("negative dissipation {d:e} J"));
        }
    }
    if let Some(m) = num("min_passivity_margin") {
        let bound = common::MARGIN_SHARE * largest(&text, "kinetic_energy");
        if m < -bound {
            out.push(format!("passivity margin {m:e} J below -{bound:e}"));
        }
    }
    out
}

/// The largest value of a CSV's column (0 without it).
fn largest(csv: &str, column: &str) -> f64 {
    let mut lines = csv.lines();
    let Some(j) = lines
        .next()
        .and_then(|h| h.split(',').position(|c| c == column))
    else {
        return 0.0;
    };
    lines
        .filter_map(|l| l.split(',').nth(j)?.parse::<f64>().ok())
        .fold(0.0, f64::max)
}

#[test]
fn every_bundled_world_holds_the_invariants_on_each_plant() {
    let mut problems = Vec::new();
    let plotted = tmp("invariants.svg");
    for r in runs() {
        for p in broken(r) {
            problems.push(format!("{} --plant {}: {p}", r.world, r.plant));
        }
        let Some(csv) = &r.csv else { continue };
        if r.code == 0 {
            let file = tmp(&format!("invariants-{}-{}.csv", r.world, r.plant));
            std::fs::write(&file, csv).unwrap();
            let o = cobot(&[
                "plot",
                file.to_str().unwrap(),
                "-o",
                plotted.to_str().unwrap(),
            ]);
            if !o.status.success() {
                problems.push(format!(
                    "{} --plant {}: cobot plot: {}",
                    r.world,
                    r.plant,
                    text(&o)
                ));
            }
            let _ = std::fs::remove_file(&file);
        }
        let again = run(r.world, r.plant);
        if again.code != r.code || again.csv != r.csv {
            problems.push(format!(
                "{} --plant {}: a second run gave other bytes",
                r.world, r.plant
            ));
        }
    }
    // The worst chatter of them all, for the record (docs/performance.md).
    if let Some((r, (column, w))) = runs()
        .iter()
        .filter_map(|r| Some((r, chatter(&String::from_utf8_lossy(r.csv.as_ref()?))?)))
        .max_by(|a, b| a.1 .1.share.total_cmp(&b.1 .1.share))
    {
        eprintln!("worst chatter: {} --plant {}, {column}: {:.4} of its changes alternate, 95th-percentile change {:.4} rad/s, four alternating changes from t = {:.3} s", r.world, r.plant, w.share, w.p95, w.from);
    }
    assert!(
        problems.is_empty(),
        "{} broken:\n{}",
        problems.len(),
        problems.join("\n")
    );
}
