//! The energy ledger of the physics plant over every bundled physics world: the
//! work done on the cobot (by the human, and by a payload's pull) equals its
//! kinetic energy plus what creep, skids and contacts took, within 1e-3.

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
        assert!(residual.abs() < 1e-3, "{name}: {residual:.3e}");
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
