//! The stepping API: a world stepped with empty commands is `cobot run`; a user's
//! steering rates, direction or push replace the world's for a step; bad commands
//! are refused and change nothing.

use crate::common::{jib, scenario, scooter};
use cobot::cobot::Kinematics;
use cobot::control::Direction;
use cobot::math::wrap_half_pi;
use cobot::plant::Physical;
use cobot::sim::{
    AnyScenario, Command, CommandError, CsvSink, MemorySink, Observation, Scenario, Simulation,
    Status, StepError, StepRow,
};
use nalgebra::{SVector, Vector1};
use std::sync::Arc;

/// Steps `s` to its end, each step's command chosen from its observation; the
/// rows logged and the error that stopped it, if one did.
fn drive<A: Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    mut choose: impl FnMut(&Observation<N, C>) -> Command<N, C>,
) -> (Vec<StepRow<N, C>>, Option<StepError>) {
    let mut sink = MemorySink::default();
    let mut sim = Simulation::new(Arc::new(s.clone()));
    sim.reset(None, &mut sink).unwrap();
    loop {
        let cmd = choose(&sim.observe().unwrap());
        match sim.step(&cmd, &mut sink) {
            Ok(Status::Running) => {}
            Ok(Status::Finished) => return (sink.rows, None),
            Err(e) => return (sink.rows, Some(e)),
        }
    }
}

/// The CSV bytes of a run of `s`, by `Scenario::run` and by stepping it, each
/// with the error that ended it (`None`: it ran to its end).
type Ended = (Vec<u8>, Option<String>);

fn csv_both<A: Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
) -> (Ended, Ended) {
    let mut run = CsvSink::new(Vec::new(), &s.coordinates()).unwrap();
    let ran = s
        .run(&s.settings, &mut run, None)
        .err()
        .map(|e| e.to_string());
    let mut stepped = CsvSink::new(Vec::new(), &s.coordinates()).unwrap();
    let mut sim = Simulation::new(Arc::new(s.clone()));
    sim.reset(None, &mut stepped).unwrap();
    let stopped = loop {
        match sim.step(&Command::NONE, &mut stepped) {
            Ok(Status::Running) => {}
            Ok(_) => break None,
            Err(e) => break Some(e.to_string()),
        }
    };
    ((run.into_inner(), ran), (stepped.into_inner(), stopped))
}

#[test]
fn stepping_with_empty_commands_writes_the_run_s_csv() {
    for (name, plant) in [
        ("jib_line", "kinematic"),
        ("jib_line", "physics"),
        ("scooter_helix", "kinematic"),
        ("scooter_obstacle", "physics"),
        ("fault_servo_stuck", "physics"),
        ("arm4_paper", "physics"),
        ("study_walls", "physics"),
    ] {
        let plant = format!("\"{plant}\"");
        let any = scenario(name, &[("sim.plant", &plant)]);
        let ((a, ran), (b, stopped)) = cobot::each_scenario!(&any, s => csv_both(s));
        assert!(a.len() > 10_000, "{name} {plant}: {} bytes", a.len());
        assert!(
            a == b,
            "{name} {plant}: the stepped CSV differs from the run's"
        );
        // Every one of these runs to its end, both ways.
        assert_eq!((&ran, &stopped), (&None, &None), "{name} {plant}");
    }
}

#[test]
fn a_direction_fed_the_controller_s_own_reproduces_its_run() {
    // The sampled loop: the command is the one the controller would send.
    for (name, set) in [
        ("jib_line", vec![("sim.plant", "\"physics\"")]),
        ("scooter_helix", vec![("sim.plant", "\"physics\"")]),
    ] {
        let any = scenario(name, &set);
        let worst = cobot::each_scenario!(&any, s => {
            let (own, e) = drive(s, |_| Command::NONE);
            assert!(e.is_none(), "{name}: {e:?}");
            let mut given = 0;
            let (fed, e) = drive(s, |o| match o.sensed.direction {
                Some(d) => {
                    given += 1;
                    Command::along(d)
                }
                None => Command::NONE,
            });
            assert!(e.is_none(), "{name}: {e:?}");
            assert!(given + 1 >= fed.len() as u64 * s.settings.log_every, "{name}: {given} directions");
            assert_eq!(own.len(), fed.len());
            own.iter()
                .zip(&fed)
                .map(|(a, b)| (a.config - b.config).amax())
                .fold(0.0, f64::max)
        });
        // The same command by the same arithmetic: the same bits.
        assert_eq!(worst, 0.0, "{name}: {worst:e}");
    }
    // The paper's continuous loop holds a command over the step: a direction and
    // the rates it gives are one command; against the loop that evaluates its law
    // at every RK4 stage they differ by the hold, small at dt = 1 ms.
    let s = jib("jib_line", &[]);
    let (own, _) = drive(&s, |_| Command::NONE);
    let (fed, e) = drive(&s, |o| Command::along(o.sensed.direction.unwrap()));
    assert!(e.is_none(), "{e:?}");
    let (rates, _) = drive(&s, |o| {
        let d = o.sensed.direction.unwrap();
        let sensors = o.sensed.sensors.unwrap();
        let fwd = s.follower.forward(&sensors);
        Command::steer(
            cobot::control::steer_along(
                &s.follower.model,
                s.follower.heading_gain,
                &sensors,
                &fwd,
                &d,
            )
            .rate,
        )
    });
    let gap = |a: &[StepRow<2, 1>], b: &[StepRow<2, 1>]| {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a.config - b.config).amax())
            .fold(0.0, f64::max)
    };
    assert_eq!(gap(&fed, &rates), 0.0);
    let held = gap(&own, &fed);
    eprintln!("jib_line kinematic: a held direction is {held:.3e} m from the continuous law");
    assert!(held > 0.0 && held < 1e-5, "held over the step: {held:e}");
}

/// A user's steering controller: PD on the heading error toward a direction that
/// leans back onto the path, through the model's tangent transformation.
fn pd_steering(
    s: &Scenario<cobot::cobot::Jib, 2, 1>,
    o: &Observation<2, 1>,
    lean: f64,
    kp: f64,
) -> Command<2, 1> {
    let (Some(sensors), Some(r)) = (o.sensed.sensors, o.sensed.reference) else {
        return Command::NONE;
    };
    let tp = r.point.tangent;
    let error = sensors.config - r.point.point;
    let across = error - tp * error.dot(&tp);
    let want = (tp - across * lean).normalize();
    let angle = s
        .follower
        .model
        .steering_for(&sensors.config, &want, &sensors.steering);
    Command::steer(Vector1::new(
        kp * wrap_half_pi(angle[0] - sensors.steering[0]),
    ))
}

#[test]
fn a_user_s_pd_steering_controller_follows_the_jib_s_line() {
    for plant in ["\"kinematic\"", "\"physics\""] {
        // From the world's start (Fig. 8), 1.06 m off the line.
        let s = jib("jib_line", &[("sim.plant", plant)]);
        let (rows, e) = drive(&s, |o| pd_steering(&s, o, 4.0, 20.0));
        assert!(e.is_none(), "{plant}: {e:?}");
        let start = rows[0].distance;
        let end = rows.last().unwrap().distance;
        assert!(start > 1.0, "{plant}: starts {start}");
        eprintln!("{plant}: PD steering from {start:.4} m to {end:.3e} m off the line");
        assert!(end < 1e-3, "{plant}: ends {end} m off the line");
    }
}

#[test]
fn bad_commands_are_refused_by_name_and_change_nothing() {
    let s = jib("jib_line", &[("sim.plant", "\"physics\"")]);
    let mut sink = MemorySink::default();
    let mut sim = Simulation::new(Arc::new(s.clone()));
    assert!(matches!(
        sim.step(&Command::NONE, &mut sink),
        Err(StepError::Over)
    ));
    sim.reset(None, &mut sink).unwrap();
    let refused = |sim: &mut Simulation<_, 2, 1>,
                   cmd: Command<2, 1>,
                   sink: &mut MemorySink<2, 1>| match sim.step(&cmd, sink) {
        Err(StepError::Command(e)) => e,
        other => panic!("{cmd:?} was taken: {other:?}"),
    };
    for _ in 0..500 {
        sim.step(&Command::NONE, &mut sink).unwrap();
    }
    let nan = refused(&mut sim, Command::steer(Vector1::new(f64::NAN)), &mut sink);
    assert!(
        matches!(nan, CommandError::NotFinite { field: "steering_rates", index: 0, value } if value.is_nan()),
        "{nan:?}"
    );
    assert!(
        nan.to_string().starts_with("steering_rates[0] = NaN"),
        "{nan}"
    );
    let force = refused(
        &mut sim,
        Command::push(SVector::from([1.0, f64::INFINITY])),
        &mut sink,
    );
    assert!(force.to_string().starts_with("force[1] = inf"), "{force}");
    let long = refused(
        &mut sim,
        Command::along(Direction {
            tangent: SVector::from([1.0, 1.0]),
            curvature: SVector::zeros(),
        }),
        &mut sink,
    );
    assert!(matches!(long, CommandError::NotUnit { .. }), "{long}");
    let both = refused(
        &mut sim,
        Command {
            steering_rates: Some(Vector1::new(0.0)),
            direction: Some(Direction {
                tangent: SVector::from([1.0, 0.0]),
                curvature: SVector::zeros(),
            }),
            ..Command::NONE
        },
        &mut sink,
    );
    assert_eq!(both, CommandError::Both);
    let speed = refused(
        &mut sim,
        Command {
            speed: Some(0.1),
            ..Command::NONE
        },
        &mut sink,
    );
    assert!(
        matches!(speed, CommandError::WrongPlant { field: "speed", .. }),
        "{speed}"
    );
    // None of it changed the run.
    while let Ok(Status::Running) = sim.step(&Command::NONE, &mut sink) {}
    let (clean, _) = drive(&s, |_| Command::NONE);
    assert_eq!(clean.len(), sink.rows.len());
    for (a, b) in clean.iter().zip(&sink.rows) {
        assert_eq!(a.config, b.config);
        assert_eq!(a.steering_rate, b.steering_rate);
    }
    // The ideal plant takes a speed, not a force.
    let k = jib("jib_line", &[]);
    let (_, e) = drive(&k, |_| Command::push(SVector::from([1.0, 0.0])));
    match e {
        Some(StepError::Command(CommandError::WrongPlant { field: "force", .. })) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_faulted_servo_takes_no_user_command() {
    let s = scooter("fault_servo_stuck", &[]);
    // The stuck servo (CVT 1) from 6.0 s to 6.5 s.
    let mut refused = None;
    let (rows, e) = drive(&s, |o| {
        if o.truth.time >= 6.1 && refused.is_none() {
            refused = Some(o.truth.time);
            Command::steer(SVector::from([0.0, 0.1, 0.0]))
        } else {
            Command::NONE
        }
    });
    match e {
        Some(StepError::Command(CommandError::ServoFaulted { cvt: 1 })) => {}
        other => panic!("{other:?}"),
    }
    assert!((rows.last().unwrap().time - 6.1).abs() < 2e-3);
    // Outside the fault the same command is taken.
    let (_, e) = drive(&s, |o| {
        if (1.0..1.01).contains(&o.truth.time) {
            Command::steer(SVector::from([0.0, 0.1, 0.0]))
        } else {
            Command::NONE
        }
    });
    assert!(e.is_none(), "{e:?}");
}

#[test]
fn a_user_s_person_replaces_the_world_s() {
    // Physics: the person lets go at 1 s. From then on the person does no work,
    // and the energy ledger keeps closing.
    let s = jib("jib_line", &[("sim.plant", "\"physics\"")]);
    let (rows, e) = drive(&s, |o| {
        if o.truth.time >= 1.0 {
            Command::push(SVector::zeros())
        } else {
            Command::NONE
        }
    });
    assert!(e.is_none(), "{e:?}");
    let at = |t: f64| rows.iter().find(|r| r.time >= t - 1e-9).unwrap();
    let (one, end) = (at(1.0), rows.last().unwrap());
    assert!(one.energy_in > 0.1, "{}", one.energy_in);
    assert!((end.energy_in - at(1.001).energy_in).abs() < 1e-12);
    assert!(end.plant.kinetic_energy <= at(1.001).plant.kinetic_energy + 1e-9);
    assert!(rows.iter().all(|r| r.passivity_margin > -1e-6));
    // Every row a command was sent for (the last ends the run: none follows it).
    assert!(rows[..rows.len() - 1]
        .iter()
        .filter(|r| r.time > 1.0)
        .all(|r| r.hand.force == [0.0, 0.0]));
    // The ideal plant: the person stands still from 1 s; the cobot does too.
    let k = jib("jib_line", &[]);
    let (rows, e) = drive(&k, |o| {
        if o.truth.time >= 1.0 {
            Command {
                speed: Some(0.0),
                ..Command::NONE
            }
        } else {
            Command::NONE
        }
    });
    assert!(e.is_none(), "{e:?}");
    let still = rows.iter().filter(|r| r.time >= 1.0).collect::<Vec<_>>();
    assert!(still.len() > 5);
    assert!(still.iter().all(|r| r.config == still[0].config));
    // The speed of every row a command was sent for.
    assert!(still[..still.len() - 1].iter().all(|r| r.speed == 0.0));
}

#[test]
fn a_seed_given_at_reset_replaces_the_world_s() {
    let s = jib(
        "jib_line",
        &[("sim.plant", "\"physics\""), ("noise.config", "1e-4")],
    );
    let rows = |seed: Option<u64>| {
        let mut sink = MemorySink::default();
        let mut sim = Simulation::new(Arc::new(s.clone()));
        sim.reset(seed, &mut sink).unwrap();
        for _ in 0..300 {
            sim.step(&Command::NONE, &mut sink).unwrap();
        }
        sim.observe().unwrap().sensed.sensors.unwrap().config
    };
    assert_eq!(rows(Some(7)), rows(Some(7)));
    assert_ne!(rows(Some(7)), rows(Some(8)));
    assert_eq!(rows(None), rows(Some(0)));
}

#[test]
fn observations_sense_what_the_controller_senses() {
    let any = scenario("scooter_wall", &[]);
    let AnyScenario::Scooter(s) = any else {
        unreachable!()
    };
    let mut modes = std::collections::BTreeSet::new();
    let (rows, e) = drive(&s, |o| {
        modes.insert(o.sensed.mode.code() as i64);
        assert_eq!(o.sensed.mode, o.truth.mode);
        let sensed = o.sensed.sensors.unwrap();
        assert_eq!(sensed.config, o.truth.config, "noise-free sensors");
        Command::NONE
    });
    assert!(e.is_none(), "{e:?}");
    assert!(rows.len() > 100);
    // Free mode and the wall both seen.
    assert!(modes.contains(&2) && modes.contains(&3), "{modes:?}");
}

#[test]
fn a_law_runs_over_a_sweep_as_it_runs_alone() {
    use cobot::sweep::{parse_vary, Design, Sampling, Shard, Sweep};
    let set = vec![("sim.plant".to_string(), "\"physics\"".to_string())];
    let design = Design::new(
        vec![parse_vary("model.rho=[0.95, 1.05]").unwrap()],
        None,
        0,
        Sampling::Random,
    )
    .unwrap();
    let sweep = Sweep::new("jib_line", set.clone(), design).unwrap();
    // A law that lets the world's own controller act, but for a nudge at 1 s.
    let law = || -> Box<dyn cobot::sim::Law<2, 1>> {
        Box::new(|o: &Observation<2, 1>| {
            if (1.0..1.05).contains(&o.truth.time) {
                Command::steer(Vector1::new(0.5))
            } else {
                Command::NONE
            }
        })
    };
    let mut swept = Vec::new();
    sweep
        .run_law::<cobot::cobot::Jib, 2, 1>(
            Shard::ALL,
            2,
            &law,
            &mut |_, values, o| {
                swept.push((values[0], o.summary.unwrap().final_distance));
                Ok(())
            },
            &|| {},
        )
        .unwrap();
    assert_eq!(swept.len(), 2);
    for (rho, distance) in swept {
        let s = jib(
            "jib_line",
            &[
                ("sim.plant", "\"physics\""),
                ("model.rho", &rho.to_string()),
            ],
        );
        let (rows, e) = drive(&s, |o| law().command(o));
        assert!(e.is_none());
        assert_eq!(rows.last().unwrap().distance, distance, "rho {rho}");
    }
    // A law for another cobot's world is refused case by case.
    let scooter_law =
        || -> Box<dyn cobot::sim::Law<3, 3>> { Box::new(|_: &Observation<3, 3>| Command::NONE) };
    let mut statuses = Vec::new();
    sweep
        .run_law::<cobot::cobot::Scooter, 3, 3>(
            Shard::ALL,
            1,
            &scooter_law,
            &mut |_, _, o| {
                statuses.push(format!("{:?}", o.status));
                Ok(())
            },
            &|| {},
        )
        .unwrap();
    assert!(
        statuses
            .iter()
            .all(|s| s.contains("not this world's cobot")),
        "{statuses:?}"
    );
}

#[test]
fn the_funnel_example_draws_the_jib_onto_its_line() {
    let exe = std::path::Path::new(env!("CARGO_BIN_EXE_cobot"))
        .with_file_name("examples")
        .join("funnel");
    let o = std::process::Command::new(&exe)
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", exe.display()));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Every case of the sweep ends within 2 mm of the line.
    let ends: Vec<f64> = out
        .lines()
        .filter(|l| l.trim_start().starts_with("rho = "))
        .map(|l| {
            l.split(": ")
                .nth(1)
                .unwrap()
                .split(' ')
                .next()
                .unwrap()
                .parse()
                .unwrap()
        })
        .collect();
    assert_eq!(ends.len(), 5, "{out}");
    assert!(ends.iter().all(|&d| d < 2e-3), "{out}");
}

#[test]
fn a_user_s_rates_pass_the_servos_limits_and_the_row_has_what_was_sent() {
    // On the physics plant the supervisor limits a command's change per step
    // and its size, the user's as the controller's: a step from the world's
    // rate to 1000 rad/s is sent as the largest changes the servos follow, and
    // each CSV row has the rate sent. (In free mode: turning hard away from a
    // path would end the run where the world's follower can no longer steer.)
    let s = jib("jib_free", &[("sim.log_every", "1")]);
    let (max_rate, max_change) = (s.supervisor.max_rate, s.supervisor.max_rate_change);
    assert!(max_change < max_rate);
    let mut sink = MemorySink::default();
    let mut sim = Simulation::new(Arc::new(s));
    sim.reset(None, &mut sink).unwrap();
    let mut wanted = Vec::new();
    for _ in 0..100 {
        wanted.push(sim.observe().unwrap().truth.steering_rate[0]);
        sim.step(&Command::steer(Vector1::new(1000.0)), &mut sink)
            .unwrap();
    }
    let sent: Vec<f64> = sink.rows.iter().map(|r| r.steering_rate[0]).collect();
    assert_eq!(sent.len(), 100);
    // The first row: one change above the rate sent before the run (none, 0).
    assert!((sent[0] - max_change).abs() < 1e-12, "{}", sent[0]);
    assert_ne!(
        sent[0], wanted[0],
        "the row has what was sent, not the world's own"
    );
    for w in sent.windows(2) {
        assert!((w[1] - w[0]).abs() <= max_change * (1.0 + 1e-12), "{w:?}");
        assert!(w[1] <= max_rate);
    }
    let steps = (max_rate / max_change).ceil() as usize;
    assert!(
        sent[steps..].iter().all(|&r| r == max_rate),
        "{:?}",
        &sent[..steps + 2]
    );
}

/// A hand's force is a force operator's: pushed at the handle, off Scooter's
/// reference point (so it turns the chassis too), with the world's wavering,
/// step for step the rows of a script operator giving the same force.
#[test]
fn a_hand_force_is_the_script_operator_s_force_at_the_handle() {
    let set = |op: &'static str| {
        [
            ("operator", op),
            ("noise.operator", "0.5"),
            ("plant.handle", "[0.3, 0.1]"),
            ("sim.duration", "1.5"),
            ("sim.plant", "\"physics\""),
        ]
    };
    let scripted = scooter(
        "scooter_free",
        &set(r#"{kind = "script", keys = [[0.0, 6.0, 2.5, 0.0]]}"#),
    );
    let idle = scooter(
        "scooter_free",
        &set(r#"{kind = "script", keys = [[0.0, 0.0, 0.0, 0.0]]}"#),
    );
    let (by_script, e1) = drive(&scripted, |_| Command::NONE);
    let (by_hand, e2) = drive(&idle, |_| Command::hand([6.0, 2.5]));
    assert!(e1.is_none() && e2.is_none(), "{e1:?} {e2:?}");
    assert_eq!(by_script.len(), by_hand.len());
    let turned = by_hand.last().unwrap().config[2];
    assert!(
        turned.abs() > 1e-3,
        "the handle's offset turns the chassis: {turned}"
    );
    // Every field, to the last bit (Debug prints each f64 exactly), but the
    // last row's push: no command follows the last row, which shows the
    // world's own (idle) person there.
    let n = by_hand.len() - 1;
    for (a, b) in by_script[..n].iter().zip(&by_hand[..n]) {
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "step {}", a.step);
    }
    assert_eq!(by_script[n].config, by_hand[n].config);
    // Both pushes at once are refused.
    let both = Command::<3, 3> {
        force: Some(SVector::zeros()),
        hand: Some([1.0, 0.0]),
        ..Command::NONE
    };
    assert_eq!(both.check(), Err(CommandError::TwoPushes));
}
