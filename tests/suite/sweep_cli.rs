//! `cobot sweep` and `cobot merge` as a user meets them: determinism across runs,
//! threads and shards, one row per case, every case replayable alone, and
//! arguments refused before anything runs.

use crate::common;

use common::cli::{cobot, text, tmp};

#[test]
fn a_sweep_gives_byte_identical_csv_twice_and_on_one_or_two_threads() {
    let mut outs = Vec::new();
    for (name, threads) in [("sw_a.csv", "1"), ("sw_b.csv", "2"), ("sw_c.csv", "2")] {
        let path = tmp(name);
        let o = cobot(&[
            "sweep",
            "scooter_push",
            "--set",
            "sim.duration=3",
            "--vary",
            "model.wheels.0.x=0.24:0.26:3",
            "--vary",
            "plant.wheels.1.mu=uniform:0.5:1.0",
            "--samples",
            "2",
            "--seed",
            "5",
            "--threads",
            threads,
            "--csv",
            path.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        outs.push(std::fs::read(&path).unwrap());
    }
    assert_eq!(String::from_utf8_lossy(&outs[0]).lines().count(), 1 + 6);
    assert!(
        outs[0] == outs[1] && outs[1] == outs[2],
        "sweep CSVs differ between runs or thread counts"
    );
}

#[test]
fn a_sweep_table_has_one_row_per_case_and_errors_grow_with_the_mismatch() {
    let o = cobot(&[
        "sweep",
        "scooter_helix",
        "--vary",
        "model.wheels.0.x=0.25:0.29:5",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 6, "{out}");
    let errs: Vec<f64> = lines[1..]
        .iter()
        .map(|l| l.split_whitespace().nth(3).unwrap().parse().unwrap())
        .collect();
    assert!(
        errs.windows(2).all(|w| w[1] > w[0]),
        "final errors {errs:?}"
    );
}

#[test]
fn bad_sweep_arguments_are_rejected_before_anything_runs() {
    for (args, needle) in [
        (vec!["--vary", "model.wheels.0.z=0:1:3"], "model.wheels.0.z"),
        (vec!["--vary", "controller.lambda=1:2:0"], "empty"),
        (
            vec!["--vary", "controller.lambda=-1:1:3"],
            "controller.lambda",
        ),
        (vec!["--vary", "controller.lambda=uniform:1:2"], "--samples"),
        (vec!["--vary", "controller.lambda"], "expected"),
        (
            vec!["--vary", "controller.lambda=1:2:100000000000"],
            "more than a sweep runs",
        ),
        (
            vec![
                "--vary",
                "controller.lambda=1:2:3",
                "--vary",
                "controller.lambda=4:5:2",
            ],
            "varied twice",
        ),
        (
            vec!["--vary", "controller.lambda=1:2:3", "--samples", "4"],
            "repeat the same cases",
        ),
        (
            vec!["--vary", "controller.lambda=1:2:3", "--case", "3"],
            "3 cases",
        ),
        (
            vec![
                "--vary",
                "controller.lambda=1:2:3",
                "--csv",
                "worlds/scooter_helix.toml",
            ],
            "world file",
        ),
        (
            vec![
                "--vary",
                "controller.lambda=1:2:3",
                "--csv",
                "/nonexistent/dir/s.csv",
            ],
            "/nonexistent/dir/s.csv",
        ),
        (
            vec![
                "--vary",
                "controller.lambda=1:2:3",
                "--csv",
                "same.out",
                "--save",
                "same.out",
            ],
            "also given to --csv",
        ),
    ] {
        let mut a = vec!["sweep", "worlds/scooter_helix.toml"];
        a.extend(args.iter());
        let o = cobot(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
        assert!(o.stdout.is_empty(), "{args:?} ran: {}", text(&o));
    }
}

/// The sweep of the shard tests: a grid and a random range, 12 short cases.
const SHARDED: &[&str] = &[
    "sweep",
    "scooter_push",
    "--set",
    "sim.duration=1",
    "--vary",
    "model.wheels.0.x=[0.24, 0.25, 0.26]",
    "--vary",
    "plant.wheels.1.mu=uniform:0.5:1.0",
    "--samples",
    "4",
    "--seed",
    "11",
    "--quiet",
];

fn sharded(extra: &[&str]) -> std::process::Output {
    let mut a = SHARDED.to_vec();
    a.extend(extra);
    cobot(&a)
}

#[test]
fn four_shards_run_as_separate_processes_merge_into_the_single_machine_csv() {
    let whole = tmp("shard_whole.csv");
    let o = sharded(&["--csv", whole.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let whole = std::fs::read_to_string(&whole).unwrap();
    let lines: Vec<&str> = whole.lines().collect();
    assert_eq!(lines.len(), 1 + 12, "{whole}");
    assert!(
        lines[0].starts_with("sweep,cases,case,model.wheels.0.x,"),
        "{}",
        lines[0]
    );
    // Every row says which sweep it is of: its fingerprint and case count.
    let hash = lines[1].split(',').next().unwrap();
    assert_eq!(hash.len(), 16, "{}", lines[1]);
    for (i, l) in lines[1..].iter().enumerate() {
        assert!(l.starts_with(&format!("{hash},12,{i},")), "row {i}: {l}");
        assert!(l.contains(",ok,"), "row {i}: {l}");
    }
    // As a batch engine runs them: four processes at once, one shard each.
    let dir = tmp("shards");
    std::fs::create_dir_all(&dir).unwrap();
    let args: Vec<String> = SHARDED.iter().map(|a| format!("'{a}'")).collect();
    let script = format!(
        "printf '0\\n1\\n2\\n3\\n' | xargs -P 4 -I K '{}' {} --shard K/4 --csv '{}/sK.csv'",
        env!("CARGO_BIN_EXE_cobot"),
        args.join(" "),
        dir.display()
    );
    let o = std::process::Command::new("sh")
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    assert!(o.status.success(), "{script}: {}", text(&o));
    let shards: Vec<String> = (0..4)
        .map(|k| dir.join(format!("s{k}.csv")).display().to_string())
        .collect();
    let first = std::fs::read_to_string(&shards[1]).unwrap();
    assert!(first
        .lines()
        .next()
        .unwrap()
        .starts_with("sweep,cases,shard,case,"));
    assert!(first
        .lines()
        .skip(1)
        .zip([1, 5, 9])
        .all(|(l, i)| l.starts_with(&format!("{hash},12,1/4,{i},"))));
    assert_eq!(first.lines().count(), 1 + 3);
    let merged = dir.join("merged.csv");
    // Shards in any order.
    let o = cobot(&[
        "merge",
        merged.to_str().unwrap(),
        &shards[2],
        &shards[0],
        &shards[3],
        &shards[1],
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(&merged).unwrap(),
        whole,
        "merged shards differ from the single-machine sweep"
    );
}

#[test]
fn shards_that_do_not_belong_together_are_refused_and_nothing_is_written() {
    let dir = tmp("bad_shards");
    std::fs::create_dir_all(&dir).unwrap();
    let path = |n: &str| dir.join(n).display().to_string();
    for k in 0..3 {
        let o = sharded(&[
            "--shard",
            &format!("{k}/3"),
            "--csv",
            &path(&format!("s{k}.csv")),
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let o = sharded(&[
        "--shard",
        "1/3",
        "--set",
        "sim.duration=0.9",
        "--csv",
        &path("other.csv"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // A shard with a row taken out.
    let s2 = std::fs::read_to_string(path("s2.csv")).unwrap();
    let cut: Vec<&str> = s2
        .lines()
        .filter(|l| l.split(',').nth(3) != Some("5"))
        .collect();
    std::fs::write(path("cut.csv"), cut.join("\n") + "\n").unwrap();
    let out = path("out.csv");
    let mut refused = 0;
    for (inputs, needle) in [
        (vec!["s0.csv", "s1.csv"], "shard 2/3 is missing"),
        (vec!["s0.csv", "s1.csv", "s1.csv", "s2.csv"], "given twice"),
        (vec!["s0.csv", "other.csv", "s2.csv"], "another sweep"),
        (vec!["s0.csv", "s1.csv", "cut.csv"], "expected case 5"),
        (
            vec!["s0.csv", "s1.csv", "s2.csv", "out.csv"],
            "also an input",
        ),
    ] {
        let mut a = vec!["merge".to_string(), out.clone()];
        a.extend(inputs.iter().map(|i| path(i)));
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = cobot(&a);
        assert_eq!(o.status.code(), Some(2), "{inputs:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{inputs:?}: {}", text(&o));
        assert!(
            !std::path::Path::new(&out).exists()
                && !std::path::Path::new(&(out.clone() + ".partial")).exists()
        );
        refused += 1;
    }
    assert_eq!(refused, 5);
    let o = cobot(&[
        "merge",
        &out,
        &path("s2.csv"),
        &path("s0.csv"),
        &path("s1.csv"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn every_case_replays_alone_with_the_same_numbers() {
    let csv = tmp("replay.csv");
    let o = sharded(&["--csv", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let table = std::fs::read_to_string(&csv).unwrap();
    let cols: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let fe = cols.iter().position(|c| *c == "final_error").unwrap();
    let sets = sharded(&["--print-sets"]);
    assert!(sets.status.success(), "{}", text(&sets));
    let sets = String::from_utf8_lossy(&sets.stdout).to_string();
    assert_eq!(sets.lines().count(), 12);
    let mut compared = 0;
    for i in [0usize, 5, 11] {
        let row: Vec<&str> = table.lines().nth(1 + i).unwrap().split(',').collect();
        // The printed line, as a shell reads it.
        let line = sets.lines().nth(i).unwrap();
        let command = line.strip_prefix(&format!("case {i}: cobot ")).unwrap();
        let o = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!(
                "'{}' {command} --json",
                env!("CARGO_BIN_EXE_cobot")
            ))
            .output()
            .unwrap();
        assert!(o.status.success(), "{line}: {}", text(&o));
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(
            json["final_error"].as_f64().unwrap(),
            row[fe].parse::<f64>().unwrap(),
            "case {i} replayed by its --set line"
        );
        let o = sharded(&["--case", &i.to_string(), "--json"]);
        assert!(o.status.success(), "{}", text(&o));
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(
            json["final_error"].as_f64().unwrap(),
            row[fe].parse::<f64>().unwrap(),
            "case {i} by --case"
        );
        compared += 1;
    }
    assert_eq!(compared, 3);
}

#[test]
fn drawn_values_a_field_refuses_are_rejected_rows_grouped_at_the_end() {
    // rho ~ N(0.1, 0.3): some draws are negative, which the jib refuses.
    let csv = tmp("rejected.csv");
    let o = cobot(&[
        "sweep",
        "jib_line",
        "--set",
        "sim.duration=0.5",
        "--vary",
        "model.rho=normal:0.1:0.3",
        "--samples",
        "40",
        "--seed",
        "3",
        "--quiet",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let table = std::fs::read_to_string(&csv).unwrap();
    // Past the identity (sweep, cases) and the case.
    let rows: Vec<Vec<&str>> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(3).collect())
        .collect();
    assert_eq!(rows.len(), 40);
    let (mut ok, mut rejected) = (0, 0);
    for r in &rows {
        let rho: f64 = r[0].parse().unwrap();
        match (r[1], *r.last().unwrap()) {
            ("ok", "") => {
                assert!(rho > 0.0, "{r:?}");
                ok += 1;
            }
            ("rejected", "rejected") => {
                assert!(rho <= 0.0, "{r:?}");
                assert!(r[2..r.len() - 1].iter().all(|c| c.is_empty()), "{r:?}");
                rejected += 1;
            }
            other => panic!("unexpected {other:?} in {r:?}"),
        }
    }
    assert!(ok >= 20 && rejected >= 5, "ok {ok} rejected {rejected}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("{rejected} of 40 cases did not run to their end"))
            && err.contains(&format!("rejected: {rejected} cases"))
            && err.contains("model.rho: must be positive")
            && err.contains("(value set by --vary model.rho)"),
        "{err}"
    );
}

/// A sweep's CSV opens in readers that know nothing of cobot: Python's
/// `csv.DictReader` and `pandas.read_csv` with no options take its first line
/// as the header and every row as one case, the sweep's fingerprint on each.
#[test]
fn a_sweep_csv_reads_in_python_with_no_options() {
    let csv = tmp("plain_sweep.csv");
    let o = sharded(&["--csv", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let script = "import csv, sys\n\
        rows = list(csv.DictReader(open(sys.argv[1])))\n\
        assert len(rows) == 12, len(rows)\n\
        assert [int(r['case']) for r in rows] == list(range(12))\n\
        assert len({r['sweep'] for r in rows}) == 1 and all(r['cases'] == '12' for r in rows)\n\
        print(sum(float(r['final_error']) for r in rows if r['status'] == 'ok'))\n";
    let o = std::process::Command::new("python3")
        .args(["-c", script, csv.to_str().unwrap()])
        .output()
        .expect("python3, which the test command needs, is on this machine");
    assert!(o.status.success(), "{}", text(&o));
    let total: f64 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap();
    assert!(total.is_finite() && total > 0.0, "{total}");
    // And pandas, from the test environment (python/requirements-dev.txt).
    let python = crate::common::python::python();
    let script = "import pandas, sys\n\
        t = pandas.read_csv(sys.argv[1])\n\
        assert list(t['case']) == list(range(12)), list(t.columns)\n\
        assert t['sweep'].nunique() == 1 and (t['cases'] == 12).all()\n\
        print(t.loc[t['status'] == 'ok', 'final_error'].sum())\n";
    let o = std::process::Command::new(&python)
        .args(["-c", script, csv.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let by_pandas: f64 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap();
    assert!(
        (by_pandas - total).abs() <= 1e-12 * total,
        "{by_pandas} against {total}"
    );
}

/// More shards than cases: the shards past the last case hold none and merge
/// adds nothing of them (given or not); a whole sweep is no shard.
#[test]
fn shards_past_the_last_case_hold_nothing_and_a_whole_sweep_is_no_shard() {
    let dir = tmp("many_shards");
    std::fs::create_dir_all(&dir).unwrap();
    let path = |n: &str| dir.join(n).display().to_string();
    let few = |extra: &[&str]| {
        let mut a = vec![
            "sweep",
            "jib_line",
            "--set",
            "sim.duration=0.2",
            "--vary",
            "model.rho=[0.9, 1.1]",
            "--quiet",
        ];
        a.extend(extra);
        let o = cobot(&a);
        assert!(o.status.success(), "{}", text(&o));
    };
    few(&["--csv", &path("whole.csv")]);
    for k in 0..4 {
        few(&[
            "--shard",
            &format!("{k}/4"),
            "--csv",
            &path(&format!("s{k}.csv")),
        ]);
    }
    assert_eq!(
        std::fs::read_to_string(path("s3.csv"))
            .unwrap()
            .lines()
            .count(),
        1
    );
    for given in [
        vec!["s0.csv", "s1.csv"],
        vec!["s3.csv", "s1.csv", "s2.csv", "s0.csv"],
    ] {
        let out = path("merged.csv");
        let mut a = vec!["merge".to_string(), out.clone()];
        a.extend(given.iter().map(|g| path(g)));
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = cobot(&a);
        assert!(o.status.success(), "{given:?}: {}", text(&o));
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            std::fs::read_to_string(path("whole.csv")).unwrap()
        );
    }
    let o = cobot(&["merge", &path("again.csv"), &path("whole.csv")]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("whole.csv:1: is a whole sweep, not a shard"),
        "{}",
        text(&o)
    );
}
