//! Faults and long runs: every fault kind in a bundled world completes, is
//! reported, gets the passive response where it is detectable, never produces a
//! NaN or a jump in the commanded steering rate; a soak run stays bounded.

use crate::common;

use cobot::control::Mode;
use cobot::sim::{Event, MemorySink, Metrics, MetricsConfig};

const KINDS: [&str; 7] = [
    "servo_stuck",
    "servo_slow",
    "sensor_dropout",
    "sensor_spike",
    "sensor_nan",
    "force_spike",
    "skip_update",
];

#[test]
fn every_fault_world_completes_reports_the_fault_and_recovers() {
    for kind in KINDS {
        let name = format!("fault_{kind}");
        let s = common::scooter(&name, &[]);
        let mut sink = MemorySink::default();
        s.run(&s.settings, &mut sink, None)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let injected = sink
            .events
            .iter()
            .filter(|e| matches!(e, Event::FaultInjected { .. }))
            .count();
        let ended = sink
            .events
            .iter()
            .filter(|e| matches!(e, Event::FaultEnded { .. }))
            .count();
        assert_eq!(
            (injected, ended),
            (1, 1),
            "{name}: events {:?}",
            sink.events
        );
        let holds = sink
            .events
            .iter()
            .filter(|e| matches!(e, Event::Hold { .. }))
            .count();
        let resumes = sink
            .events
            .iter()
            .filter(|e| matches!(e, Event::Resume { .. }))
            .count();
        // Faults the readings reveal get the passive response, and it ends.
        let detectable = !matches!(kind, "force_spike" | "skip_update");
        if detectable {
            assert!(
                holds >= 1 && resumes == holds,
                "{name}: {holds} holds, {resumes} resumes"
            );
            assert!(
                sink.rows.iter().any(|r| r.mode == Mode::Hold),
                "{name}: no hold in the rows"
            );
        }
        assert!(
            sink.rows.iter().all(|r| r
                .config
                .iter()
                .chain(r.steering.iter())
                .chain(r.steering_rate.iter())
                .chain(r.error.iter())
                .all(|v| v.is_finite())
                && r.alignment.is_finite()
                && r.speed.is_finite()),
            "{name}: a NaN in the state"
        );
        // Never a jump in the commanded rate beyond what the servo can follow.
        let worst = sink
            .rows
            .windows(2)
            .map(|w| (w[1].steering_rate - w[0].steering_rate).amax())
            .fold(0.0, f64::max);
        assert!(
            worst <= s.supervisor.max_rate_change * (1.0 + 1e-12),
            "{name}: commanded rate jumped by {worst} > {}",
            s.supervisor.max_rate_change
        );
        // Within those bounds, no limit cycle either (the chatter invariant).
        common::chatter::assert_none(&name, &sink.rows);
        // Back on the path by the end.
        let last = sink.rows.last().unwrap();
        assert!(
            last.error.norm() < 1e-3,
            "{name}: final error {:.3e}",
            last.error.norm()
        );
        eprintln!("{name}: {holds} hold(s), held {:.3} s, largest rate change per step {worst:.3} rad/s, final error {:.2e}", sink.rows.iter().filter(|r| r.mode == Mode::Hold).count() as f64 * s.settings.dt, last.error.norm());
    }
}

#[test]
fn a_nominal_run_never_holds() {
    for name in ["scooter_push", "scooter_replay", "scooter_goal"] {
        let s = common::scooter(name, &[]);
        let mut sink = MemorySink::default();
        s.run(&s.settings, &mut sink, None).unwrap();
        assert!(
            !sink.events.iter().any(|e| matches!(e, Event::Hold { .. })),
            "{name}: {:?}",
            sink.events
        );
    }
}

#[test]
fn faults_are_in_the_csv_and_the_summary() {
    let csv = crate::common::cli::tmp("fault.csv");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args([
            "run",
            "fault_sensor_nan",
            "--csv",
            csv.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["faults_injected"].as_u64(), Some(1));
    assert_eq!(v["holds"].as_u64(), Some(1));
    assert!(v["hold_time"].as_f64().unwrap() > 0.2);
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let mode = header
        .iter()
        .position(|h| *h == "mode")
        .expect("a mode column");
    let held = text
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(mode) == Some("1"))
        .count();
    assert!((290..=400).contains(&held), "{held} held rows");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args(["run", "fault_sensor_nan"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("faults injected") && out.contains("holds"),
        "{out}"
    );
}

#[test]
fn bad_faults_are_rejected_by_key() {
    let push = common::bundled("scooter_push");
    for (fault, needle) in [
        (
            "kind = \"servo_stuck\"\nstart = 1.0\nduration = 0.5\ncvt = 3",
            "faults.0.cvt",
        ),
        (
            "kind = \"servo_slow\"\nstart = 1.0\nduration = 0.5\nfactor = 2.0",
            "faults.0.factor",
        ),
        (
            "kind = \"sensor_nan\"\nstart = 1.0\nduration = 0.5",
            "faults.0.sensor",
        ),
        (
            "kind = \"force_spike\"\nstart = 1.0\nduration = 0.5\nforce = [1.0]",
            "faults.0.force",
        ),
        (
            "kind = \"skip_update\"\nstart = 1.0\nduration = -0.5",
            "faults.0.duration",
        ),
        ("kind = \"meteor\"\nstart = 1.0\nduration = 0.5", "meteor"),
    ] {
        let text = format!("{push}\n[[faults]]\n{fault}\n");
        let err = cobot::world::World::from_text("f.toml", &text, &[])
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle), "{fault}: {err}");
    }
}

/// A few simulated minutes on the physics plant: error and slip stay bounded and
/// do not drift (the hour-long figures are in docs/performance.md).
#[test]
fn a_soak_run_stays_bounded() {
    let s = common::scooter(
        "scooter_push",
        &[("sim.duration", "240"), ("sim.log_every", "10")],
    );
    let mut sink = MemorySink::default();
    s.run(&s.settings, &mut sink, None).unwrap();
    let window = |a: f64, b: f64| {
        sink.rows
            .iter()
            .filter(|r| r.time >= a && r.time < b)
            .map(|r| r.distance)
            .fold(0.0, f64::max)
    };
    let (early, late) = (window(20.0, 60.0), window(200.0, 240.0));
    let slip = sink
        .rows
        .iter()
        .map(|r| r.plant.slip.amax())
        .fold(0.0, f64::max);
    eprintln!("soak 240 s: largest distance to the path 20-60 s {early:.3e}, 200-240 s {late:.3e}; peak slip {slip:.2e} m/s");
    assert!(
        late < 1e-3 && late <= 1.5 * early.max(1e-6),
        "distance grew from {early:.3e} to {late:.3e}"
    );
    assert!(slip < 1e-4, "peak slip {slip:.3e}");
    let mut m = Metrics::new(MetricsConfig::default());
    for r in &sink.rows {
        cobot::sim::Sink::row(&mut m, r).unwrap();
    }
    assert_eq!(m.summary(0.0).skids, 0);
}

#[test]
fn the_supervisor_limits_are_world_fields() {
    // Very noisy sensors (2 cm, 20 mrad) look like disagreeing wheels to the
    // default limits; a world that knows its sensors can widen them.
    let noisy = [("sim.plant", "\"physics\""), ("noise.config", "0.02")];
    let holds = |extra: &[(&str, &str)]| {
        let mut set = noisy.to_vec();
        set.extend_from_slice(extra);
        let s = common::scooter("scooter_helix", &set);
        let mut sink = MemorySink::default();
        s.run(&s.settings, &mut sink, None).unwrap();
        sink.events
            .iter()
            .filter(|e| matches!(e, Event::Hold { .. }))
            .count()
    };
    assert!(holds(&[]) >= 1);
    assert_eq!(
        holds(&[
            ("controller.supervisor.disagreement_limit", "0.05"),
            ("controller.supervisor.jump_limit", "0.5")
        ]),
        0
    );
    let err = cobot::world::World::from_text(
        "s.toml",
        common::bundled("scooter_push"),
        &[("controller.supervisor.clear_time".into(), "-1".into())],
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("controller.supervisor.clear_time"), "{err}");
}

/// A force spike is `(fx, fy, tz)`: on a SCARA arm (x, y, z, theta) its torque
/// turns the heading and no part of it lifts the arm. The step it starts on is
/// the first where the two runs differ: there the person's wrench differs by the
/// spike exactly.
#[test]
fn a_force_spike_on_a_scara_arm_turns_it_and_does_not_lift_it() {
    let arm = |faults: &str| {
        let cobot::world::AnyScenario::Serial4(s) = common::scenario(
            "arm4_paper",
            &[("sim.plant", "\"physics\""), ("faults", faults)],
        ) else {
            unreachable!()
        };
        common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}")).rows
    };
    let plain = arm("[]");
    let spiked =
        arm(r#"[{ kind = "force_spike", start = 2.0, duration = 0.1, force = [3.0, -2.0, 0.5] }]"#);
    let k = plain
        .iter()
        .zip(&spiked)
        .position(|(a, b)| a.plant.wrench != b.plant.wrench)
        .expect("the spike moves the wrench");
    let d = spiked[k].plant.wrench - plain[k].plant.wrench;
    assert!((spiked[k].time - 2.0).abs() < 2e-3, "at {}", spiked[k].time);
    // The spike added to the same wrench: exact but for the sum's rounding.
    let spike = [3.0, -2.0, 0.0, 0.5];
    assert!(
        (0..4).all(|i| (d[i] - spike[i]).abs() <= 1e-12 * (1.0 + plain[k].plant.wrench[i].abs())),
        "at {}: {d}",
        spiked[k].time
    );
}

/// What a run with a hold near a wall must show: a hold, every hold ended
/// ([`every_hold_ended`]), and less than 5 cm into the wall (a fifth of
/// Scooter's reach from its centre to a wheel).
fn assert_held_off_the_wall(case: &str, world: &str, duration: f64) {
    let s = cobot::world::World::from_text("w.toml", world, &[])
        .and_then(|w| w.build())
        .unwrap_or_else(|e| panic!("{case}: {e}"));
    let (_, m) = s.run_with_metrics(None);
    eprintln!(
        "{case}: {:.1} mm into the wall, {} holds, held {:.3} s",
        m.max_penetration * 1e3,
        m.holds,
        m.hold_time
    );
    assert!(m.holds >= 1, "{case}: no hold");
    assert!(
        every_hold_ended(&m, duration),
        "{case}: a hold did not end: {:?}",
        m.events
    );
    assert!(
        m.max_penetration < 0.05,
        "{case}: {} m into the wall",
        m.max_penetration
    );
}

/// Every hold of a run ended (resumed), but one begun too near the run's end
/// `duration` to: within a quarter second of it (the supervisor's 0.1 s of
/// sound readings, after a skid that may outlast the hold's start).
fn every_hold_ended(m: &cobot::sim::Summary, duration: f64) -> bool {
    let event = |kind: &str| m.events.iter().find(|e| e.kind == kind);
    let resumes = event("resume").map_or(0, |e| e.count);
    let late = event("hold").is_some_and(|e| e.last >= duration - 0.25);
    resumes == m.holds || (late && resumes + 1 == m.holds)
}

/// A hold near a wall keeps the chassis off it, and ends. Scooter is pushed
/// into `scooter_wall`'s wall at 30 degrees (with a torque too, so that it
/// turns as it goes) and one wheel's servo sticks for 0.5 s as it arrives or
/// slides along: the supervisor holds the steering. The hold aligns the CVTs
/// with the motion kept off the wall (its part into the wall removed), their
/// rates led as the chassis turns; the stuck wheel skids meanwhile. The test
/// asks what [`assert_held_off_the_wall`] says. Measured (`--
/// --nocapture`): at most 28 mm in, 0.6 to 1.3 s held in all. Aligned with the motion itself the chassis went 73, 875 and
/// 101 mm in (no torque); with the heading loop alone (no lead) the holds
/// lasted to the end of the run.
#[test]
fn a_hold_on_a_wall_keeps_the_chassis_off_it_and_ends() {
    let text = common::bundled("scooter_wall");
    let keys = "keys = [[0.0, 8.660254, 5.0, 0.0], [2.5, 8.660254, -5.0, 0.0], [4.0, 8.660254, -5.0, 0.0]]";
    assert!(text.contains(keys), "scooter_wall's push changed");
    for torque in [0.0, 0.5] {
        for start in [0.9, 1.2, 1.4] {
            let pushed = text.replace(keys, &keys.replace(", 0.0]", &format!(", {torque}]")));
            let world = format!(
                "{pushed}\n[[faults]]\nkind = \"servo_stuck\"\nstart = {start}\nduration = 0.5\ncvt = 1\n"
            );
            let case = format!("torque {torque} N m, stuck at {start} s");
            assert_held_off_the_wall(&case, &world, 4.0);
        }
    }
}

/// A hold begun on a reading that is not a number follows what is wrong
/// after it: Scooter pushed hard (15 N at 20 degrees, 0.2 N m) in a 3 m
/// room whose wall guards its outline, its steering readings NaN for 0.5 s.
/// The NaN holds the steering still; the CVTs, skidding, disagree after it,
/// and the hold aligns them kept off the wall until they agree. The test
/// asks what [`assert_held_off_the_wall`] says. Measured: 9.7
/// mm in, 2.36 s held in all over 9 holds. Held still for as long as the
/// hold lasted, the chassis went 5.38 m out of the room, held 4.49 s to the
/// end.
#[test]
fn a_hold_on_a_reading_not_a_number_keeps_off_the_walls_after_it() {
    let world = "cobot = \"scooter\"\n[plant]\nmass = 20.0\n[path]\nkind = \"line\"\npoint = [1.5, 1.5, 0.0]\ndirection = [0.939693, 0.342020, 0.0]\n[fixtures.free]\nmass = 20.0\n[[fixtures.walls]]\nshape = \"polygon\"\nvertices = [[0, 0], [3, 0], [3, 3], [0, 3]]\nforbid = \"outside\"\noutline = true\nmax_accel = 1.0\n[operator]\nkind = \"script\"\nframe = \"world\"\ninterpolation = \"step\"\nkeys = [[0.0, 14.095389, 5.130302, 0.2], [6.0, 14.095389, 5.130302, 0.2]]\n[sim]\nplant = \"physics\"\nduration = 6.0\n[initial]\nconfig = [1.5, 1.5, 0.0]\ndirection = [0.939693, 0.342020, 0.0]\n[[faults]]\nkind = \"sensor_nan\"\nstart = 1.51\nduration = 0.5\nsensor = \"steering\"\n";
    assert_held_off_the_wall("steering NaN", world, 6.0);
}

/// A reading that is not a number during a hold for another fault holds the
/// steering still: the hold that aligned the CVTs would otherwise steer by
/// the NaN (the run had stopped on a steering command that was not a
/// number). `fault_servo_stuck`'s stuck servo (from 6 s, 0.5 s), and the
/// configuration read as NaN from 6.2 s for 0.1 s, and likewise the
/// steering angles.
#[test]
fn a_nan_during_a_hold_holds_the_steering_still_and_the_run_goes_on() {
    for sensor in ["config", "steering"] {
        let world = format!(
            "{}\n[[faults]]\nkind = \"sensor_nan\"\nsensor = \"{sensor}\"\nstart = 6.2\nduration = 0.1\n",
            common::bundled("fault_servo_stuck")
        );
        let s = match cobot::world::World::from_text("w.toml", &world, &[]).and_then(|w| w.build())
        {
            Ok(cobot::sim::AnyScenario::Scooter(s)) => s,
            other => panic!("{sensor}: {other:?}"),
        };
        let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{sensor}: {e}"));
        assert!(
            sink.rows
                .iter()
                .all(|r| r.steering_rate.iter().all(|x| x.is_finite())),
            "{sensor}: a steering rate that is not a number"
        );
        let at = |t: f64| sink.rows.iter().find(|r| r.time >= t - 1e-9).unwrap();
        assert!(
            at(6.15).mode == Mode::Hold,
            "{sensor}: no hold for the stuck servo before the NaN"
        );
        let during = at(6.25);
        assert!(
            during.mode == Mode::Hold,
            "{sensor}: not holding during the NaN"
        );
        // Still: the rates brought to zero within the servo's acceleration
        // limit (2 rad/s a step) in the 50 ms since the NaN began.
        assert!(
            during.steering_rate.iter().all(|x| x.abs() < 1e-12),
            "{sensor}: steering at {:?} rad/s during the NaN",
            during.steering_rate
        );
        assert!(
            at(7.5).mode != Mode::Hold,
            "{sensor}: still holding at 7.5 s"
        );
    }
}
