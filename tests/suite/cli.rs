//! The command line as a user meets it: exit codes, messages that name the
//! problem, outputs, overrides, determinism.

use crate::common;

use common::cli::{cobot, text, tmp};

#[test]
fn every_bundled_world_checks_and_runs_to_completion() {
    for (name, _) in cobot::world::bundled::WORLDS {
        let file = format!("worlds/{name}.toml");
        let o = cobot(&["check", &file]);
        assert!(o.status.success(), "check {file}: {}", text(&o));
        let o = cobot(&["run", &file, "--json"]);
        assert!(o.status.success(), "run {file}: {}", text(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let spec = common::world(name, &[]).spec;
        let duration: f64 = spec.sim.duration;
        assert!(
            (v["simulated_time"].as_f64().unwrap() - duration).abs() < 1e-9,
            "{name}: {v}"
        );
        // The kinematic plant is the paper's continuous loop: its error vanishes. The
        // physics plant is sampled at 1 kHz through lagging servos: it holds the path
        // to a fraction of a millimetre.
        let physics = v["max_constraint_force"].as_f64().unwrap() > 0.0;
        let bound = if physics { 1e-3 } else { 1e-5 };
        // With fixtures the human decides where the cobot goes: `path` is only a
        // reference there (tests/suite/fixtures.rs checks what the fixtures must do).
        assert!(
            spec.fixtures.is_some() || v["final_error"].as_f64().unwrap() < bound,
            "{name}: {v}"
        );
    }
}

#[test]
fn summary_table_names_its_figures() {
    let o = cobot(&["run", "jib_line"]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    for k in [
        "steps",
        "simulated time",
        "wall time",
        "real-time factor",
        "error at the end",
        "after settling",
    ] {
        assert!(out.contains(k), "summary lacks {k}: {out}");
    }
}

#[test]
fn a_fixture_world_s_summary_gives_its_fixture_times_not_path_settling() {
    let o = cobot(&["run", "scooter_wall"]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("time free / wall / guide [s]"), "{out}");
    assert!(!out.contains("settling"), "{out}");
    let o = cobot(&["run", "scooter_wall", "--json", "--quiet"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let times: Vec<f64> = v["fixture_time"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    let total: f64 = times.iter().sum();
    let simulated = v["simulated_time"].as_f64().unwrap();
    // Every step is free or on the wall: the times add up to the run (less the
    // last step, which no row follows).
    assert!(
        times[0] > 1.0 && times[1] > 0.5 && times[2] == 0.0,
        "{times:?}"
    );
    assert!((total - simulated).abs() <= 2e-3, "{total} of {simulated}");
    // A path world keeps the settling figures.
    let o = cobot(&["run", "jib_line"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("settling pathlength"));
}

#[test]
fn csv_has_the_documented_columns_and_one_row_per_step() {
    let path = tmp("scooter.csv");
    let o = cobot(&[
        "run",
        "scooter_helix",
        "--csv",
        path.to_str().unwrap(),
        "--set",
        "sim.duration=0.5",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(o.stdout.is_empty(), "--quiet printed {}", text(&o));
    let csv = std::fs::read_to_string(&path).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for col in [
        "t",
        "s",
        "sp",
        "x",
        "y",
        "theta",
        "err_norm",
        "err_x",
        "err_y",
        "err_theta",
        "phi_0",
        "phi_1",
        "phi_2",
        "speed",
    ] {
        assert!(header.contains(&col), "missing column {col}: {header:?}");
    }
    assert_eq!(csv.lines().count(), 1 + 501, "header plus one row per step");
    // err_norm is the norm of the err_ columns.
    let idx = |c: &str| header.iter().position(|h| *h == c).unwrap();
    for line in csv.lines().skip(1).step_by(50) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let n = (v[idx("err_x")].powi(2) + v[idx("err_y")].powi(2) + v[idx("err_theta")].powi(2))
            .sqrt();
        assert!((n - v[idx("err_norm")]).abs() < 1e-12);
    }
    assert!(!path.with_extension("csv.partial").exists());
}

#[test]
fn the_same_world_twice_gives_byte_identical_csv() {
    let (a, b) = (tmp("det_a.csv"), tmp("det_b.csv"));
    for p in [&a, &b] {
        let o = cobot(&[
            "run",
            "scooter_helix",
            "--csv",
            p.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success());
    }
    let (x, y) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(x.len() > 100_000);
    assert!(x == y, "the two CSVs differ");
}

#[test]
fn a_changed_gain_changes_the_result() {
    let settle = |lambda: &str| {
        let o = cobot(&[
            "run",
            "jib_line",
            "--json",
            "--set",
            &format!("controller.lambda={lambda}"),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["settling_pathlength"].as_f64().unwrap()
    };
    let (slow, fast) = (settle("1"), settle("2"));
    // A double pole at -lambda: settling pathlength scales like 1/lambda.
    assert!(
        fast < 0.6 * slow,
        "lambda 2 settles at s = {fast}, lambda 1 at s = {slow}"
    );
}

#[test]
fn log_every_thins_the_csv() {
    let path = tmp("thin.csv");
    let o = cobot(&[
        "run",
        "jib_line",
        "--csv",
        path.to_str().unwrap(),
        "--log-every",
        "10",
        "--quiet",
    ]);
    assert!(o.status.success());
    assert_eq!(
        std::fs::read_to_string(&path).unwrap().lines().count(),
        1 + 801
    );
}

#[test]
fn a_failed_run_keeps_its_csv_under_a_partial_name_and_exits_1() {
    // Gains too high for this start: the law swings T until it is perpendicular to
    // T_p (at t = 0.1 s), where the law is singular. The run stops there.
    let path = tmp("fail.csv");
    let _ = std::fs::remove_file(&path);
    let world = tmp("fail.toml");
    std::fs::write(
        &world,
        common::bundled("jib_line").replace("lambda = 2.0", "lambda = 4.0"),
    )
    .unwrap();
    let o = cobot(&[
        "run",
        world.to_str().unwrap(),
        "--csv",
        path.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let msg = text(&o);
    assert!(
        msg.contains("perpendicular") && msg.contains("fail.csv.partial"),
        "{msg}"
    );
    assert!(!path.exists(), "a failed run left a complete-looking CSV");
    let partial = std::fs::read_to_string(path.with_extension("csv.partial")).unwrap();
    assert!(partial.lines().count() > 1, "nothing kept");
}

/// Malformed and non-physical worlds and bad arguments: each exits 2 and names
/// the problem; none panics.
#[test]
fn bad_input_is_rejected_with_exit_code_2_and_the_problem_named() {
    let jib = common::bundled("jib_line");
    let scooter = common::bundled("scooter_helix");
    let uni = common::bundled("unicycle_waypoints");
    let push = common::bundled("scooter_push");
    let shove = common::bundled("scooter_shove");
    let replay = common::bundled("scooter_replay");
    let cases: Vec<(&str, String, Vec<&str>, &str)> = vec![
        ("toml syntax", jib.replace("rho = 1.0", "rho = = 1.0"), vec![], "syntax"),
        ("unknown key", jib.replace("rho = 1.0", "rho = 1.0\nrhoo = 2.0"), vec![], "rhoo"),
        ("unknown section", format!("{jib}\n[plantt]\nx = 1\n"), vec![], "plantt"),
        ("wrong type", jib.replace("rho = 1.0", "rho = \"one\""), vec![], "plant.rho"),
        ("missing path", jib.replace("[path]\nkind = \"line\"\npoint = [0.0, 0.0]\ndirection = [1.0, 1.0]", ""), vec![], "path"),
        ("missing cobot", jib.replace("cobot = \"jib\"", ""), vec![], "cobot"),
        ("unknown cobot", jib.replace("cobot = \"jib\"", "cobot = \"tricycle\""), vec![], "tricycle"),
        ("unknown path kind", jib.replace("kind = \"line\"", "kind = \"spiral\""), vec![], "spiral"),
        ("negative rho", jib.replace("rho = 1.0", "rho = -1.0"), vec![], "plant.rho"),
        ("nan rho", jib.replace("rho = 1.0", "rho = nan"), vec![], "plant.rho"),
        ("infinite dt", jib.replace("dt = 0.001", "dt = inf"), vec![], "sim.dt"),
        ("zero dt", jib.replace("dt = 0.001", "dt = 0.0"), vec![], "sim.dt"),
        ("negative duration", jib.replace("duration = 8.0", "duration = -8.0"), vec![], "sim.duration"),
        ("zero lambda", jib.replace("lambda = 2.0", "lambda = 0.0"), vec![], "controller.lambda"),
        ("kp without kd", jib.replace("lambda = 2.0", "kp = [1.0, 1.0]"), vec![], "controller.kd"),
        ("wrong dimension", jib.replace("config = [1.5, 0.0]", "config = [1.5, 0.0, 0.0]"), vec![], "initial.config"),
        ("zero direction", jib.replace("direction = [0.0, 1.0]", "direction = [0.0, 0.0]"), vec![], "initial.direction"),
        ("perpendicular start", jib.replace("direction = [1.0, 1.0]", "direction = [1.0, 0.0]"), vec![], "perpendicular"),
        ("jib path through the pivot", jib.replace("direction = [0.0, 1.0]", "direction = [0.0, -1.0]"), vec![], "pivot"),
        ("cart on the pivot", jib.replace("config = [1.5, 0.0]", "config = [0.01, 0.0]"), vec![], "pivot"),
        ("unsorted profile", jib.replace("[4.0, 2.5]", "[9.0, 2.5]"), vec![], "operator.profile.2"),
        ("speed and profile", jib.replace("kind = \"speed\"", "kind = \"speed\"\nspeed = 1.0"), vec![], "operator.speed"),
        ("coincident wheels", scooter.replace("x = -0.125\ny = -0.2165", "x = -0.125\ny = 0.2165"), vec![], "coincide"),
        ("collinear wheels", scooter.replace("x = -0.125\ny = 0.2165", "x = 0.0\ny = 0.0").replace("y = -0.2165", "y = 0.0"), vec![], "one line"),
        ("two wheels", scooter.replace("[[plant.wheels]]\nx = 0.25\ny = 0.0\n", ""), vec![], "exactly 3 wheels"),
        ("helix for the jib", jib.replace("kind = \"line\"\npoint = [0.0, 0.0]\ndirection = [1.0, 1.0]", "kind = \"helix\"\ncenter = [0.0, 0.0]\nradius = 1.0\npitch = 1.0\nstart_theta = 0.0"), vec![], "helix"),
        ("repeated waypoint", uni.replace("[1.0, 0.6], [2.0, 0.2]", "[1.0, 0.6], [1.0, 0.6]"), vec![], "path.points.2"),
        ("sharp waypoints", uni.replace("[1.0, 0.6], [2.0, 0.2]", "[1.0, 0.6], [1.01, 0.6], [1.0, 0.602]"), vec![], "too sharply"),
        ("steering that disagrees", scooter.replace("steering = [1.5707963267948966, 1.5707963267948966, 1.5707963267948966]", "steering = [1.5707963267948966, 0.0, 1.5707963267948966]"), vec![], "disagree"),
        ("bad --set value", jib.to_string(), vec!["--set", "controller.lambda=-3"], "controller.lambda"),
        ("unknown --set key", jib.to_string(), vec!["--set", "controller.lamda=3"], "lamda"),
        ("--set into a value", jib.to_string(), vec!["--set", "plant.rho.x=3"], "plant.rho"),
        ("--set out of range", scooter.to_string(), vec!["--set", "plant.wheels.7.x=3"], "out of range"),
        ("--set without =", jib.to_string(), vec!["--set", "controller.lambda"], "key=value"),
        ("--log-every 0", jib.to_string(), vec!["--log-every", "0"], "log-every"),
        ("negative friction", push.replace("mu = 0.8\n[[plant.wheels]]\nx = -0.125\ny = 0.2165", "mu = -0.8\n[[plant.wheels]]\nx = -0.125\ny = 0.2165"), vec![], "plant.wheels.0.mu"),
        ("zero mass", push.replace("mass = 20.0", "mass = 0.0"), vec![], "plant.mass"),
        ("zero servo bandwidth", push.replace("bandwidth = 200.0", "bandwidth = 0.0"), vec![], "plant.servo.bandwidth"),
        ("unicycle on physics", uni.to_string(), vec!["--plant", "physics"], "no physics model"),
        ("force operator on the kinematic plant", shove.to_string(), vec!["--plant", "kinematic"], "physics plant"),
        ("unsorted script", shove.replace("[3.0, 0.0, 0.0, 0.0], [3.001", "[3.0, 0.0, 0.0, 0.0], [2.001"), vec![], "operator.keys.4"),
        ("missing force log", replay.replace("logs/scooter_replay.csv", "logs/nope.csv"), vec![], "cannot read the force log"),
        ("unsorted force log", replay.replace("logs/scooter_replay.csv", "bad_log.csv"), vec![], "not after the previous row"),
        ("bad row in force log", replay.replace("logs/scooter_replay.csv", "bad_row.csv"), vec![], "line 3"),
    ];
    std::fs::write(tmp("bad_log.csv"), "t,fx,fy\n0.0,1,0\n0.5,1,0\n0.4,1,0\n").unwrap();
    std::fs::write(tmp("bad_row.csv"), "t,fx,fy\n0.0,1,0\n0.5,one,0\n").unwrap();
    assert!(cases.len() >= 25);
    for (what, world, extra, needle) in &cases {
        let path = tmp(&format!(
            "bad_{}.toml",
            what.replace(' ', "_").replace('-', "")
        ));
        std::fs::write(&path, world).unwrap();
        let mut args = vec!["run", path.to_str().unwrap()];
        args.extend(extra.iter());
        let o = cobot(&args);
        let msg = text(&o);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{what}: exit {:?}: {msg}",
            o.status.code()
        );
        assert!(
            msg.contains(needle),
            "{what}: message does not name `{needle}`: {msg}"
        );
        assert!(!msg.contains("panicked"), "{what}: {msg}");
    }
    // Coinciding wheels on the physics plant are told once, not again as the
    // chassis without mass they would leave (tried as a new user would).
    let path = tmp("bad_coinciding_physics.toml");
    std::fs::write(
        &path,
        push.replace("x = -0.125\ny = -0.2165", "x = -0.125\ny = 0.2165"),
    )
    .unwrap();
    let o = cobot(&["check", path.to_str().unwrap()]);
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("coincide") && !msg.contains("no mass"),
        "{msg}"
    );
    assert_eq!(msg.matches("error:").count(), 1, "{msg}");
    // A missing file and an unknown subcommand.
    let o = cobot(&["run", "no/such/world.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("cannot read"));
    let o = cobot(&["fly"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn problems_name_file_and_line() {
    let path = tmp("lines.toml");
    std::fs::write(
        &path,
        common::bundled("jib_line").replace("rho = 1.0", "rho = -1.0"),
    )
    .unwrap();
    let o = cobot(&["check", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let msg = text(&o);
    // rho is on line 5 of the bundled jib_line world.
    assert!(
        msg.contains("lines.toml:5: error: plant.rho: must be positive (got -1)"),
        "{msg}"
    );
}

#[test]
fn worlds_lists_every_bundled_world_with_its_description() {
    let o = cobot(&["worlds"]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    for (name, _) in cobot::world::bundled::WORLDS {
        let line = out
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{name} not listed"));
        assert!(line.len() > name.len() + 10, "no description: {line}");
    }
}

#[test]
fn help_and_version() {
    let o = cobot(&["--version"]);
    assert!(
        o.status.success()
            && String::from_utf8_lossy(&o.stdout).contains(env!("CARGO_PKG_VERSION"))
    );
    for sub in ["run", "check", "worlds"] {
        let o = cobot(&[sub, "--help"]);
        assert!(o.status.success());
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("Example"),
            "{sub} --help has no example"
        );
    }
}

#[test]
fn physics_csv_has_the_physics_columns_and_is_deterministic() {
    let (a, b) = (tmp("phys_a.csv"), tmp("phys_b.csv"));
    for p in [&a, &b] {
        let o = cobot(&[
            "run",
            "worlds/scooter_shove.toml",
            "--csv",
            p.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let x = std::fs::read_to_string(&a).unwrap();
    assert!(
        x == std::fs::read_to_string(&b).unwrap(),
        "two runs of the same physics world differ"
    );
    let header: Vec<&str> = x.lines().next().unwrap().split(',').collect();
    for col in [
        "slip_0",
        "slip_1",
        "slip_2",
        "force_0",
        "force_1",
        "force_2",
        "skid_0",
        "skid_1",
        "skid_2",
        "fx",
        "fy",
        "tz",
        "kinetic_energy",
        "disagreement",
    ] {
        assert!(header.contains(&col), "missing column {col}");
    }
    // The shove (t = 3.0 to 3.2 s, 150 N > mu m g = 98 N) shows as skidding rows, and
    // none after the wheels grip again.
    let idx = |c: &str| header.iter().position(|h| *h == c).unwrap();
    let rows: Vec<Vec<f64>> = x
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let skidding = |r: &Vec<f64>| (0..3).any(|i| r[idx(&format!("skid_{i}"))] > 0.0);
    assert!(rows
        .iter()
        .any(|r| r[idx("t")] > 3.0 && r[idx("t")] < 3.3 && skidding(r)));
    assert!(
        !rows.iter().any(|r| r[idx("t")] > 4.0 && skidding(r)),
        "still skidding a second after the shove"
    );
    assert!(rows.iter().all(|r| r.iter().all(|v| v.is_finite())));
}

#[test]
fn the_summary_reports_skids() {
    let o = cobot(&["run", "worlds/scooter_shove.toml", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["skids"].as_u64().unwrap() >= 1, "{v}");
    assert!(v["max_slip"].as_f64().unwrap() > 0.01, "{v}");
    let o = cobot(&["run", "worlds/scooter_shove.toml"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("skids"));
}

#[test]
fn a_servo_too_slow_for_the_path_gives_a_warning_and_still_runs() {
    // The push circle has curvature 1/1.5; at 0.8 m/s it needs about 0.53 rad/s.
    let o = cobot(&[
        "check",
        "worlds/scooter_push.toml",
        "--set",
        "plant.servo.rate_limit=0.3",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let msg = text(&o);
    assert!(
        msg.contains("warning: plant.servo.rate_limit") && msg.contains("0.53 rad/s"),
        "{msg}"
    );
    let o = cobot(&["check", "worlds/scooter_push.toml"]);
    assert!(!text(&o).contains("warning"), "{}", text(&o));
}

/// `cobot info`: the facts before a run, checked against the worlds' own numbers.
#[test]
fn info_reports_the_path_the_steering_and_the_grip() {
    let json = |world: &str| {
        let o = cobot(&["info", world, "--json"]);
        assert!(o.status.success(), "{}", text(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    // The jib's unit circle at a top speed of 2.5 m/s: radius 1, 2.5 rad/s.
    let c = json("jib_circle");
    assert!(
        (c["tightest_radius"].as_f64().unwrap() - 1.0).abs() < 1e-12,
        "{c}"
    );
    assert!(
        (c["steering_needed"].as_f64().unwrap() - 2.5).abs() < 1e-12,
        "{c}"
    );
    assert!(c["path_length"].is_null());
    assert!((c["lap_length"].as_f64().unwrap() - std::f64::consts::TAU).abs() < 1e-12);
    // The spline's length and tightest radius against its geometry: the chords
    // of 20000 points along it from its first waypoint to its last, and the
    // least circle through three neighbouring points.
    let u = json("unicycle_waypoints");
    let s = match common::scenario("unicycle_waypoints", &[]) {
        cobot::world::AnyScenario::Unicycle(s) => s,
        _ => unreachable!(),
    };
    let path = &s.follower.path;
    let (start, end) = path.span().unwrap();
    let n = 20_000;
    let points: Vec<_> = (0..=n)
        .map(|k| path.eval(start + (end - start) * k as f64 / n as f64).point)
        .collect();
    let chords: f64 = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    // The circle through the points `h` either side of `s`.
    let circle = |s: f64, h: f64| {
        let w = [s - h, s, s + h].map(|s| path.eval(s).point);
        let (a, b, c) = (
            (w[1] - w[0]).norm(),
            (w[2] - w[1]).norm(),
            (w[2] - w[0]).norm(),
        );
        let (p, q) = (w[1] - w[0], w[2] - w[0]);
        a * b * c / (2.0 * (p.x * q.y - p.y * q.x).abs()).max(1e-300)
    };
    // The least over the samples, then refined between the samples beside it
    // (a spline's curvature may peak at a knot, between two samples).
    let step = (end - start) / n as f64;
    let (at, _) = (1..n)
        .map(|k| (k, circle(start + step * k as f64, step)))
        .fold((0, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b });
    let least_circle = (0..=2000)
        .map(|j| circle(start + step * (at as f64 - 1.0 + j as f64 / 1000.0), 1e-5))
        .fold(f64::INFINITY, f64::min);
    let waypoints: Vec<nalgebra::Vector2<f64>> =
        match &common::world("unicycle_waypoints", &[]).spec.path {
            cobot::world::schema::PathSpec::Waypoints { points, .. } => points
                .iter()
                .map(|p| nalgebra::Vector2::new(p[0], p[1]))
                .collect(),
            other => panic!("{other:?}"),
        };
    assert!(
        (points[0] - waypoints[0]).norm() < 1e-9
            && (points[n] - waypoints[waypoints.len() - 1]).norm() < 1e-9
    );
    let length = u["path_length"].as_f64().unwrap();
    let radius = u["tightest_radius"].as_f64().unwrap();
    eprintln!("unicycle_waypoints: length {length} against {chords} of chords; tightest radius {radius} against {least_circle}");
    assert!(
        (length - chords).abs() < 1e-7 * length,
        "{length} vs {chords}"
    );
    assert!(
        (radius - least_circle).abs() < 6e-5 * radius,
        "{radius} vs {least_circle}"
    );
    // scooter_shove: a 150 N shove against the least wheel friction times the weight.
    let w = common::world("scooter_shove", &[]);
    let mu = w
        .spec
        .plant
        .wheels
        .as_ref()
        .unwrap()
        .iter()
        .map(|w| w.mu)
        .fold(f64::INFINITY, f64::min);
    let grip = mu * w.spec.plant.mass.unwrap() * 9.81;
    let sh = json("scooter_shove");
    assert_eq!(sh["largest_force"].as_f64().unwrap(), 150.0);
    assert!((sh["grip"].as_f64().unwrap() - grip).abs() < 1e-9, "{sh}");
    assert!((sh["grip_margin"].as_f64().unwrap() - grip / 150.0).abs() < 1e-12);
    // The table says what the margin means; a fixture world lists its walls.
    let o = cobot(&["info", "scooter_shove"]);
    assert!(text(&o).contains("expect skids"), "{}", text(&o));
    let o = cobot(&["info", "scooter_room"]);
    let t = text(&o);
    assert!(
        t.contains("wall 0: a circle of radius 0.3 m")
            && t.contains("wall 1: a polygon of 4 vertices"),
        "{t}"
    );
    // A wall that asks more sideways than the grip gives says so (mu g with
    // the wheels' least mu, 0.8 here: 7.85 m/s^2); within it, nothing.
    let skid =
        "more than the grip gives (7.85 m/s^2, the least wheel mu times g): its turns will skid";
    assert!(!t.contains(skid), "{t}");
    let o = cobot(&[
        "info",
        "scooter_wall",
        "--set",
        "fixtures.walls.0.max_accel=50",
    ]);
    assert!(
        text(&o).contains(&format!("at most 50 m/s^2 sideways, {skid}")),
        "{}",
        text(&o)
    );
    // A bad world is refused as `check` refuses it.
    let o = cobot(&["info", "jib_line", "--set", "plant.rho=-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("plant.rho"));
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    // The reader goes away before the listing is written (as `cobot worlds |
    // head -1` does once it has its line): the process ends, without a panic.
    use std::os::unix::process::ExitStatusExt;
    for args in [["worlds"], ["schema"]] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_cobot"))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(
            o.status.success() || o.status.signal() == Some(libc::SIGPIPE),
            "{args:?}: {:?}",
            o.status
        );
    }
}

#[test]
fn connect_to_no_viewer_is_refused_unless_optional() {
    // A port nothing listens on: bound, then let go.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let csv = tmp("connect_nowhere.csv");
    let o = cobot(&[
        "run",
        "jib_line",
        "--connect",
        &url,
        "--csv",
        csv.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("no Rerun viewer listens at 127.0.0.1:"),
        "{}",
        text(&o)
    );
    assert!(!csv.exists(), "nothing ran, nothing left");
    let o = cobot(&[
        "run",
        "jib_line",
        "--connect",
        &url,
        "--viewer-optional",
        "--csv",
        csv.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("warning: --connect"), "{}", text(&o));
    assert!(csv.exists());
    let _ = std::fs::remove_file(&csv);
}

#[test]
fn info_takes_the_plant_as_run_does() {
    for plant in ["physics", "kinematic"] {
        let o = cobot(&["info", "jib_line", "--plant", plant, "--json"]);
        assert!(o.status.success(), "{}", text(&o));
        let facts: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(facts["plant"], plant);
    }
}

/// `check --plant P` checks a world for that plant, as `--set
/// sim.plant="P"` does (the messages name either): a CVT preload the
/// kinematic plant has no use for is refused on the physics plant.
#[test]
fn check_takes_the_plant_as_run_does() {
    let set = ["--set", "plant.cvt_preload=-1"];
    let kinematic = cobot(&["check", "jib_line", set[0], set[1]]);
    assert_eq!(kinematic.status.code(), Some(0), "{}", text(&kinematic));
    let by_flag = cobot(&["check", "jib_line", set[0], set[1], "--plant", "physics"]);
    let by_set = cobot(&[
        "check",
        "jib_line",
        set[0],
        set[1],
        "--set",
        "sim.plant=\"physics\"",
    ]);
    for o in [&by_flag, &by_set] {
        assert_eq!(o.status.code(), Some(2), "{}", text(o));
        assert!(
            text(o).contains("plant.cvt_preload: must be positive (got -1)"),
            "{}",
            text(o)
        );
    }
    assert_eq!(text(&by_flag), text(&by_set));
}
