//! The energy ledger of the physics plant over every bundled physics world: the
//! work done on the cobot (by the human, and by a payload's pull) equals its
//! kinetic energy plus what creep, skids and contacts took, to the step's own
//! accuracy (nothing in the step sets one to the others).

use crate::common;

#[test]
fn every_bundled_physics_world_balances_its_energy() {
    let (mut compared, mut skipped) = (0, 0);
    let mut worst: (f64, &str) = (0.0, "");
    for (name, _) in cobot::world::bundled::WORLDS {
        let s = common::scenario(name, &[]);
        let physics = cobot::each_scenario!(&s, s => s.is_physics());
        if !physics {
            skipped += 1;
            continue;
        }
        let (result, summary) = s.run_with_metrics(None);
        result.unwrap_or_else(|e| panic!("{name}: {e}"));
        let residual = summary
            .energy_residual
            .unwrap_or_else(|| panic!("{name}: no work done"));
        eprintln!(
            "{name}: work {:.6e} J, kinetic energy {:.6e} J, dissipated {:.6e} J, residual {residual:.2e} ({} skids, {} contacts)",
            summary.energy_work,
            summary.final_kinetic_energy,
            summary.energy_dissipated,
            summary.skids,
            summary.contacts
        );
        assert!(
            summary.energy_work > 0.0,
            "{name}: work {}",
            summary.energy_work
        );
        assert!(
            summary.energy_dissipated >= -1e-9 * summary.energy_work,
            "{name}: the constraints made energy ({} J)",
            summary.energy_dissipated
        );
        // Measured at 1 ms: at most 3.4e-6 (arm4_paper), and 2.0e-4 on jib_load,
        // whose cobot's ledger carries the rope's work on it (a swinging load
        // trades its energy with the cart; the residual is second order in the
        // step, tests/suite/payload.rs); held to about ten times that.
        let bound = if *name == "jib_load" { 2e-3 } else { 4e-5 };
        assert!(residual.abs() < bound, "{name}: residual {residual:.3e}");
        if residual.abs() > worst.0 {
            worst = (residual.abs(), name);
        }
        compared += 1;
    }
    eprintln!(
        "{compared} physics worlds, {skipped} kinematic; worst residual {:.2e} ({})",
        worst.0, worst.1
    );
    assert!(compared >= 20 && skipped >= 3, "{compared} / {skipped}");
    assert!(
        worst.0 < 1e-3,
        "energy residual {:.3e} on {}",
        worst.0,
        worst.1
    );
}

/// Nothing sets the energy: the step's residual and its passivity margin are its
/// own accuracy, and they shrink as second order (or faster) when the step
/// halves, on the worlds whose inertia changes with the configuration (the jib
/// circling, the four-joint arm on its helix). Measured (docs/performance.md,
/// "Energy and passivity"): jib_circle's residual 8.0e-6, 7.9e-7, 4.9e-8 and its
/// margin -1.8e-3, -4.1e-5, -1.1e-7 J at 2, 1 and 0.5 ms; arm4_paper's residual
/// 1.37e-5, 3.42e-6, 8.57e-7.
#[test]
fn the_energy_error_shrinks_as_second_order_in_the_step() {
    for name in ["jib_circle", "arm4_paper"] {
        let at = |dt: &str| {
            let s = common::scenario(name, &[("sim.plant", "physics"), ("sim.dt", dt)]);
            let (result, summary) = s.run_with_metrics(None);
            result.unwrap_or_else(|e| panic!("{name} at {dt}: {e}"));
            (
                summary.energy_residual.unwrap(),
                summary.min_passivity_margin,
            )
        };
        let runs = [at("0.002"), at("0.001"), at("0.0005")];
        eprintln!("{name}: (residual, margin) at 2, 1, 0.5 ms: {runs:?}");
        for pair in runs.windows(2) {
            let (coarse, fine) = (pair[0], pair[1]);
            assert!(
                fine.0.abs() * 3.5 <= coarse.0.abs(),
                "{name}: residual {:.3e} then {:.3e}",
                coarse.0,
                fine.0
            );
            assert!(
                fine.1 >= 0.0 || fine.1.abs() * 3.5 <= coarse.1.abs(),
                "{name}: margin {:.3e} then {:.3e}",
                coarse.1,
                fine.1
            );
        }
    }
}

/// The serial arms on the physics plant (`sim.plant = "physics"`, a person
/// holding the bundled worlds' speed): the ledger balances as on the other
/// cobots, with the SCARA arm's links riding its vertical slide.
#[test]
fn the_arms_balance_their_energy_on_the_physics_plant() {
    let mut compared = 0;
    for name in ["arm3_line", "arm4_paper"] {
        let s = common::scenario(name, &[("sim.plant", "physics"), ("operator.gain", "50")]);
        let (result, summary) = s.run_with_metrics(None);
        result.unwrap_or_else(|e| panic!("{name}: {e}"));
        let residual = summary.energy_residual.unwrap();
        eprintln!(
            "{name}: work {:.6e} J, kinetic energy {:.6e} J, dissipated {:.6e} J, residual {residual:.2e}, final error {:.2e}",
            summary.energy_work, summary.final_kinetic_energy, summary.energy_dissipated, summary.final_error
        );
        assert!(summary.energy_work > 0.0 && summary.final_kinetic_energy > 0.0);
        assert!(summary.energy_dissipated >= -1e-9 * summary.energy_work);
        // Measured: 5.2e-8 (arm3_line) and 3.4e-6 (arm4_paper).
        assert!(residual.abs() < 4e-5, "{name}: {residual:.3e}");
        assert!(
            summary.min_passivity_margin >= -1e-9,
            "{name}: {}",
            summary.min_passivity_margin
        );
        assert!(
            summary.final_error < 1e-4,
            "{name}: {}",
            summary.final_error
        );
        compared += 1;
    }
    assert_eq!(compared, 2);
}

/// An arm whose CVTs skid together gains energy (arm4_paper with a light
/// preload). The balance is checked on every step: the run stops as diverged
/// with the figure, keeps its CSV as partial, and a sweep counts the case as a
/// failure.
#[test]
fn a_run_that_breaks_its_energy_balance_stops_as_diverged() {
    use crate::common::cli::{cobot, text, tmp};
    let csv = tmp("diverged.csv");
    let o = cobot(&[
        "run",
        "arm4_paper",
        "--plant",
        "physics",
        "--set",
        "plant.cvt_preload=0.2",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let said = text(&o);
    assert_eq!(o.status.code(), Some(1), "{said}");
    assert!(
        said.contains("the energy balance broke") && said.contains("J more than it was given"),
        "{said}"
    );
    let kept = std::fs::read_to_string(csv.with_extension("csv.partial")).unwrap();
    assert!(kept.lines().count() > 1000, "{}", kept.lines().count());
    let table = tmp("diverged_sweep.csv");
    let o = cobot(&[
        "sweep",
        "arm4_paper",
        "--plant",
        "physics",
        "--vary",
        "plant.cvt_preload=[0.2, 0.3]",
        "--csv",
        table.to_str().unwrap(),
    ]);
    let rows = std::fs::read_to_string(&table).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    let failed: Vec<&str> = rows.lines().filter(|l| l.contains(",failed,")).collect();
    assert_eq!(failed.len(), 2, "{rows}");
    assert!(failed.iter().all(|l| l.ends_with(",diverged")), "{rows}");
}

/// The divergence threshold scales with the energy in play, not only with the
/// person's work: a heavy load swinging from the start on a coarse step, whose
/// integration error is far from a diverged solve, runs to its end.
#[test]
fn a_load_swinging_from_the_start_on_a_coarse_step_does_not_stop_as_diverged() {
    use crate::common::cli::{cobot, text};
    let o = cobot(&[
        "run",
        "jib_load",
        "--set",
        "payload.swing=[0.3, 0.0]",
        "--set",
        "sim.dt=0.002",
        "--set",
        "payload.mass=60",
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        (s["simulated_time"].as_f64().unwrap() - 8.0).abs() < 1e-9,
        "{s}"
    );
}
