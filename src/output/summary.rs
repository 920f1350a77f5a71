//! The summary as `cobot run` prints it: a table of the figures that apply to
//! the run (fixtures, faults, the physics plant, a person, obstacles, payloads).

use super::Summary;
use std::fmt;

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&table(self))
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.3e}"))
        .unwrap_or_else(|| "never settled".into())
}

/// The end-of-run table, a line a figure.
fn table(s: &Summary) -> String {
    let mut out = String::new();
    let mut line = |k: &str, v: String| out.push_str(&format!("  {k:<34} {v}\n"));
    line("steps", s.steps.to_string());
    line("simulated time [s]", format!("{:.3}", s.simulated_time));
    line("pathlength travelled", format!("{:.4}", s.pathlength));
    line("wall time [s]", format!("{:.3}", s.wall_time));
    line("real-time factor", format!("{:.1}", s.real_time_factor));
    line("error at the end |dR|", format!("{:.3e}", s.final_error));
    line(
        "distance to the path at the end",
        format!("{:.3e}", s.final_distance),
    );
    // A fixture world follows no path: its fixtures' figures replace the settling.
    let [free, wall, guide] = s.fixture_time;
    if free + wall + guide > 0.0 {
        line(
            "time free / wall / guide [s]",
            format!("{free:.3} / {wall:.3} / {guide:.3}"),
        );
    } else {
        line(
            &format!("settling pathlength (|dR| < {:.0e})", s.settle_tolerance),
            s.settling_pathlength
                .map(|v| format!("{v:.4}"))
                .unwrap_or_else(|| "never settled".into()),
        );
        line(
            "largest |dR| after settling",
            opt(s.max_error_after_settling),
        );
        line(
            "rms distance to path after settling",
            opt(s.rms_distance_after_settling),
        );
    }
    line(
        "largest steering rate [rad/s]",
        match s.steering_rate_used {
            Some(u) => format!(
                "{:.3} ({:.0}% of the servo limit)",
                s.max_steering_rate,
                100.0 * u
            ),
            None => format!("{:.3}", s.max_steering_rate),
        },
    );
    line(
        "largest CVT disagreement",
        format!("{:.2e}", s.max_disagreement),
    );
    line("reversals", s.reversals.to_string());
    if s.faults_injected > 0 || s.holds > 0 {
        line(
            "faults injected / holds",
            format!(
                "{} / {} (held {:.3} s)",
                s.faults_injected, s.holds, s.hold_time
            ),
        );
    }
    if s.switches > 0 || s.max_penetration > 0.0 {
        line("fixture switches", s.switches.to_string());
        if let (Some(mean), Some(max)) = (s.mean_release_delay, s.max_release_delay) {
            line(
                "wall releases, delay mean / max [s]",
                format!("{}, {mean:.3} / {max:.3}", s.wall_releases),
            );
        }
        line(
            "deepest into a wall [m]",
            format!("{:.3e}", s.max_penetration),
        );
    }
    if s.max_slip > 0.0 || s.skids > 0 || s.max_constraint_force > 0.0 {
        line(
            "lateral slip rms / peak [m/s]",
            format!("{:.2e} / {:.2e}", s.rms_slip, s.max_slip),
        );
        line(
            "largest constraint force [N]",
            format!("{:.2}", s.max_constraint_force),
        );
        line(
            "skids (steps skidding)",
            format!("{} ({})", s.skids, s.skid_steps),
        );
        line(
            "kinetic energy at the end [J]",
            format!("{:.4}", s.final_kinetic_energy),
        );
        if let Some(r) = s.energy_residual {
            line(
                "work in / dissipated [J]",
                format!(
                    "{:.4} / {:.4} (residual {r:.1e})",
                    s.energy_work, s.energy_dissipated
                ),
            );
        }
        line(
            "person's work / least passivity margin [J]",
            format!("{:.4} / {:.3e}", s.human_work, s.min_passivity_margin),
        );
    }
    if let Some(p) = &s.person {
        line(
            "person: targets reached",
            format!(
                "{} of {}{}",
                p.reach_times.len(),
                p.targets,
                p.task_time
                    .map(|t| format!(", the last at {t:.3} s"))
                    .unwrap_or_default()
            ),
        );
        line(
            "person: work (positive) [J]",
            format!("{:.4} ({:.4})", p.work, p.positive_work),
        );
        line(
            "person: force integral [N s] / peak [N]",
            format!("{:.3} / {:.3}", p.force_integral, p.peak_force),
        );
        line(
            "person: force across the motion [N]",
            format!(
                "{:.3} mean ({:.3} N s)",
                p.mean_cross_force, p.cross_impulse
            ),
        );
        line(
            "person: path error rms / max [m]",
            format!("{:.3e} / {:.3e}", p.rms_path_error, p.max_path_error),
        );
        line(
            "person: lag behind intent rms / max [m]",
            format!("{:.3e} / {:.3e}", p.rms_intent_error, p.max_intent_error),
        );
    }
    if s.max_stop_force > 0.0 {
        line("largest stop force [N]", format!("{:.2}", s.max_stop_force));
    }
    if let Some(clearance) = s.min_clearance {
        line("contacts with obstacles", s.contacts.to_string());
        line(
            "largest contact force [N]",
            format!("{:.3}", s.max_contact_force),
        );
        line("least clearance [m]", format!("{clearance:.4}"));
    }
    if s.max_payload_swing > 0.0 {
        line(
            "largest payload swing [rad]",
            format!("{:.4}", s.max_payload_swing),
        );
    }
    if s.max_payload_slide > 0.0 {
        line(
            "payload slide on the deck [m]",
            format!("{:.4}", s.max_payload_slide),
        );
    }
    out
}
