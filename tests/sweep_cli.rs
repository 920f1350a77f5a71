//! `cobot sweep` as a user meets it: determinism across runs and threads, one
//! row per case, and arguments refused before anything runs.

mod common;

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
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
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
    ] {
        let mut a = vec!["sweep", "scooter_helix"];
        a.extend(args.iter());
        let o = cobot(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
        assert!(o.stdout.is_empty(), "{args:?} ran: {}", text(&o));
    }
}
