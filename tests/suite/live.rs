//! `cobot live` driven as a page would drive it: a WebSocket client pulls the
//! handle along scripted pointer paths; the recorded rows are read back, and
//! the force log's replay world run by `cobot run` gives the same rows.

use crate::common::cli::{cobot_ok, tmp};
use crate::common::live::{Client, Live};
use serde_json::json;
use std::path::Path;
use std::time::Duration;

/// A CSV: its header and its rows.
type Table = (Vec<String>, Vec<Vec<f64>>);

/// A CSV's columns by name.
fn columns(path: &Path) -> Table {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (names, rows)
}

fn column(csv: &Table, name: &str) -> Vec<f64> {
    let i = csv.0.iter().position(|n| n == name).unwrap();
    csv.1.iter().map(|r| r[i]).collect()
}

/// The report a session printed with --json.
fn report(out: &str) -> serde_json::Value {
    let line = out
        .lines()
        .find(|l| l.starts_with('{'))
        .unwrap_or_else(|| panic!("no JSON report in:\n{out}"));
    serde_json::from_str(line).unwrap()
}

/// `cobot run` of a segment's replay world writes the very CSV the session did.
fn replays_the_same_rows(dir: &Path, segment: &serde_json::Value, csv: &str) {
    let world = dir.join(segment["world"].as_str().unwrap());
    let again = dir.join(format!("replayed-{csv}"));
    cobot_ok(&[
        "run",
        world.to_str().unwrap(),
        "--csv",
        again.to_str().unwrap(),
        "--quiet",
    ]);
    let (a, b) = (
        std::fs::read(dir.join(csv)).unwrap(),
        std::fs::read(&again).unwrap(),
    );
    assert!(a.len() > 1000, "{csv}: {} bytes", a.len());
    assert!(a == b, "{csv}: the replay's rows differ from the session's");
}

/// A five-second session of `world` on a 40 N hand, the pointer dragged along
/// `path(s)` from the handle for 4.5 s: its report and CSV.
fn dragged(
    name: &str,
    world: &str,
    path: impl Fn([f64; 2], f64) -> [f64; 2],
) -> (std::path::PathBuf, serde_json::Value, Table) {
    let dir = tmp(name);
    let live = Live::start(
        &dir,
        &[
            world,
            "--duration",
            "5",
            "--csv",
            "live.csv",
            "--json",
            "--max-force",
            "40",
        ],
        Duration::from_secs(90),
    );
    let mut c = live.driver();
    let h = handle(&mut c);
    c.drag(4.5, |s| path(h, s));
    let (out, code) = live.wait();
    assert_eq!(code, Some(0), "{out}");
    let csv = columns(&dir.join("live.csv"));
    (dir, report(&out), csv)
}

fn handle(c: &mut Client) -> [f64; 2] {
    let s = c.first_state();
    [
        s["hand"][0].as_f64().unwrap(),
        s["hand"][1].as_f64().unwrap(),
    ]
}

#[test]
fn a_drag_past_the_box_is_held_to_the_guide_and_replays_to_the_same_rows() {
    // Straight for B through the box: the guide takes the cobot round it.
    let (dir, r, csv) = dragged("live-guide", "study_guide", |h, s| [h[0] + 0.7 * s, h[1]]);
    let (mode, x, y) = (column(&csv, "mode"), column(&csv, "x"), column(&csv, "y"));
    let (ex, ey) = (column(&csv, "err_x"), column(&csv, "err_y"));
    let t = column(&csv, "t");
    let guided: Vec<usize> = (0..mode.len()).filter(|&i| mode[i] == 4.0).collect();
    let off = |from: f64| {
        guided
            .iter()
            .filter(|&&i| t[i] >= from)
            .map(|&i| ex[i].hypot(ey[i]))
            .fold(0.0, f64::max)
    };
    let (worst, settled) = (off(0.0), off(1.0));
    let top = y.iter().cloned().fold(f64::MIN, f64::max);
    let reached = x.iter().cloned().fold(f64::MIN, f64::max);
    println!(
        "guide: {} of {} rows on the guide, {:.2} mm off it at most ({:.3} mm after the first second); over the box at y = {top:.3} m, to x = {reached:.3} m",
        guided.len(),
        mode.len(),
        worst * 1e3,
        settled * 1e3
    );
    assert!(
        guided.len() * 10 >= mode.len() * 9,
        "on the guide for {} of {} rows",
        guided.len(),
        mode.len()
    );
    // Captured at the start moving along x, 20 degrees off the guide's first
    // leg: the follower's transient, then on it.
    assert!(
        worst < 0.01 && settled < 5e-4,
        "{worst} m off the guide, {settled} m after 1 s"
    );
    // Round the box (its top at y = 0.2, the guide's crest at 0.486) and on.
    assert!(top > 0.4 && reached > 2.0, "top {top}, reached {reached}");
    replays_the_same_rows(&dir, &r["segments"][0], "live.csv");
}

#[test]
fn the_wall_holds_a_drag_through_the_box_and_its_log_replays() {
    // The pointer walks for B past the box at 0.45 m/s, through the wall's
    // margin and the box's top edge: the wall takes the cobot round, the hand
    // pulling into it.
    let (dir, r, csv) = dragged("live-wall", "study_walls", |h, s| {
        [h[0] + 0.45 * s, h[1] + 0.06 * s]
    });
    let inside = column(&csv, "penetration").into_iter().fold(0.0, f64::max);
    let on_wall = column(&csv, "mode").iter().filter(|&&m| m == 3.0).count();
    let (fx, fy) = (column(&csv, "fx"), column(&csv, "fy"));
    let push = fx
        .iter()
        .zip(&fy)
        .map(|(a, b)| a.hypot(*b))
        .fold(0.0, f64::max);
    println!(
        "wall: {on_wall} rows on the wall, at most {:.3} mm inside; the largest push {push:.1} N",
        inside * 1e3
    );
    assert!(on_wall > 100, "the wall engaged for {on_wall} rows");
    assert!(inside <= 1e-3, "{inside} m inside the wall");
    assert!(
        push > 20.0 && push <= 40.0 * (1.0 + 1e-12),
        "the drag pushed into the wall ({push} N, at most 40)"
    );
    replays_the_same_rows(&dir, &r["segments"][0], "live.csv");
}

#[test]
fn switches_and_resets_are_segments_that_replay() {
    let dir = tmp("live-segments");
    let live = Live::start(
        &dir,
        &[
            "study_walls",
            "--csv",
            "live.csv",
            "--json",
            "--out",
            "pilot",
            "--save",
            "live.rrd",
            "--max-force",
            "40",
        ],
        Duration::from_secs(90),
    );
    let mut c = live.driver();
    let h = handle(&mut c);
    // Fixtures off: the drag takes the cobot into the wall's margin.
    c.send(json!({"type": "fixtures", "on": false}));
    c.drag(3.0, |s| [h[0] + 0.5 * s, h[1]]);
    c.send(json!({"type": "fixtures", "on": true}));
    // A pause and a slower time in the segment: the replay is of simulated time.
    c.send(json!({"type": "pause", "on": true}));
    std::thread::sleep(Duration::from_millis(300));
    c.send(json!({"type": "pause", "on": false}));
    c.send(json!({"type": "rate", "value": 0.5}));
    c.drag(0.5, |_| [h[0], h[1]]);
    c.send(json!({"type": "rate", "value": 1.0}));
    c.send(json!({"type": "reset"}));
    std::thread::sleep(Duration::from_millis(300));
    c.drain();
    c.drag(3.0, |s| [h[0] + 0.5 * s, h[1]]);
    live.interrupt();
    let (out, code) = live.wait();
    assert_eq!(code, Some(0), "{out}");
    let r = report(&out);
    let segments = r["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 2, "{r}");
    assert_eq!(segments[0]["world"], "pilot.toml");
    assert_eq!(segments[1]["log"], "pilot-1.force.csv");
    let switches = segments[0]["switches"].as_array().unwrap();
    assert_eq!(switches.len(), 2, "{r}");
    assert_eq!(switches[0][1], false);
    assert_eq!(switches[1][1], true);
    let world = std::fs::read_to_string(dir.join("pilot.toml")).unwrap();
    assert_eq!(world.matches("[[fixtures.switches]]").count(), 2, "{world}");
    // Off, the cobot went into the wall's margin; on, in the next segment, not.
    let deep = |csv: &str| {
        column(&columns(&dir.join(csv)), "penetration")
            .into_iter()
            .fold(0.0, f64::max)
    };
    let (off, on) = (deep("live.csv"), deep("live-1.csv"));
    println!(
        "segments: {:.1} mm into the wall's margin with the fixtures off, {:.3} mm on",
        off * 1e3,
        on * 1e3
    );
    assert!(off > 0.01, "{off}");
    assert!(on <= 1e-3, "{on}");
    replays_the_same_rows(&dir, &segments[0], "live.csv");
    replays_the_same_rows(&dir, &segments[1], "live-1.csv");
    // Each segment's recording, complete under its own name.
    for rrd in ["live.rrd", "live-1.rrd"] {
        let size = std::fs::metadata(dir.join(rrd))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(size > 10_000, "{rrd}: {size} bytes");
    }
    // A second session with the same names writes over none of these: its
    // segment, and its CSV and recording, are number 2.
    let before = std::fs::read(dir.join("live.csv")).unwrap();
    let again = Live::start(
        &dir,
        &[
            "study_walls",
            "--csv",
            "live.csv",
            "--save",
            "live.rrd",
            "--out",
            "pilot",
            "--duration",
            "0.5",
            "--json",
        ],
        Duration::from_secs(60),
    );
    let (out, code) = again.wait();
    assert_eq!(code, Some(0), "{out}");
    let second = report(&out);
    assert_eq!(second["segments"][0]["world"], "pilot-2.toml", "{second}");
    assert_eq!(std::fs::read(dir.join("live.csv")).unwrap(), before);
    for f in ["live-2.csv", "live-2.rrd", "pilot-2.force.csv"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    replays_the_same_rows(&dir, &second["segments"][0], "live-2.csv");
}

/// An HTTP request by hand: the status line of the answer.
fn status(port: u16, request: &str) -> String {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s.write_all(request.as_bytes()).unwrap();
    let mut answer = String::new();
    let _ = s.read_to_string(&mut answer);
    answer.lines().next().unwrap_or("").to_string()
}

fn refused(r: Result<tungstenite::WebSocket<std::net::TcpStream>, tungstenite::Error>) -> u16 {
    match r {
        Err(tungstenite::Error::Http(resp)) => resp.status().as_u16(),
        Err(e) => panic!("refused otherwise: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn untrusted_pages_and_messages_are_refused_counted_and_the_session_goes_on() {
    let dir = tmp("live-untrusted");
    let live = Live::start(
        &dir,
        &["study_walls", "--json", "--max-force", "30"],
        Duration::from_secs(90),
    );
    let origin = live.origin();
    // Only a page from the printed URL, on this session's origin, connects.
    assert_eq!(refused(live.connect(None, Some(&origin))), 403);
    assert_eq!(
        refused(live.connect(Some("0123456789abcdef0123456789abcdef"), Some(&origin))),
        403
    );
    assert_eq!(
        refused(live.connect(Some(&live.token), Some("http://evil.example"))),
        403
    );
    assert_eq!(
        refused(live.connect(
            Some(&live.token),
            Some(&format!("http://127.0.0.1:{}", live.port + 1))
        )),
        403
    );
    let host = format!("Host: 127.0.0.1:{}\r\n", live.port);
    assert!(status(live.port, &format!("GET / HTTP/1.1\r\n{host}\r\n")).contains("403"));
    assert!(status(
        live.port,
        &format!("GET /?token={} HTTP/1.1\r\n{host}\r\n", live.token)
    )
    .contains("200"));
    assert!(status(live.port, &format!("GET /x HTTP/1.1\r\n{host}\r\n")).contains("404"));
    assert!(status(live.port, "\u{1}\u{2}garbage\r\n\r\n").contains("400"));

    let mut a = live.driver();
    let mut b = live.driver();
    let h = handle(&mut a);
    b.first_state();
    // The watcher's drag is ignored; the driver's bad messages are counted.
    b.send(json!({"type": "drag", "x": h[0] + 1.0, "y": h[1]}));
    for bad in [
        "not json".to_string(),
        json!({"type": "drag", "x": "a", "y": 0}).to_string(),
        r#"{"type":"drag","x":1e999,"y":0}"#.to_string(),
        json!({"type": "rate", "value": 40}).to_string(),
    ] {
        a.ws.send(tungstenite::Message::text(bad)).unwrap();
    }
    a.ws.send(tungstenite::Message::binary(vec![0u8; 16]))
        .unwrap();
    // An absurd pull is capped at the hand's 30 N.
    a.drag(1.0, |_| [900.0, 900.0]);
    // A flood: the excess is dropped and counted, and the session goes on.
    for _ in 0..2000 {
        a.send(json!({"type": "drag", "x": h[0] + 0.2, "y": h[1]}));
    }
    a.drain();
    // An oversized message ends that client only.
    let mut c = live.driver();
    let _ = c.ws.send(tungstenite::Message::text("x".repeat(64 * 1024)));
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        !c.drain() || c.ws.read().is_err(),
        "the oversized client is dropped"
    );
    // The driver goes mid-drag, without a close: the hand lets go, the watcher
    // drives.
    a.send(json!({"type": "drag", "x": h[0] + 0.5, "y": h[1]}));
    std::thread::sleep(Duration::from_millis(100));
    drop(a);
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    loop {
        b.drain();
        let s = b.state.clone().unwrap();
        if s["driver"].as_u64() == Some(b.you) {
            assert!(s["pointer"].is_null(), "{s}");
            break;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "the watcher never drove: {s}"
        );
    }
    live.interrupt();
    let (out, code) = live.wait();
    assert_eq!(code, Some(0), "{out}");
    let r = report(&out);
    let stats = &r["stats"];
    println!("untrusted: {stats}");
    // Four sockets and a page without the token (the missing page and the
    // garbage are no refusals); four bad texts, one binary, one oversized.
    for (what, n) in [
        ("refused", 5),
        ("malformed", 4),
        ("binary", 1),
        ("oversized", 1),
        ("ignored", 1),
    ] {
        assert_eq!(stats[what].as_u64(), Some(n), "{what}: {stats}");
    }
    assert!(stats["flood"].as_u64().unwrap() >= 1, "{stats}");
    // What it recorded is kept: a log of capped forces, and a world that loads.
    let log = std::fs::read_to_string(dir.join("study_walls-live.force.csv")).unwrap();
    let forces: Vec<f64> = log
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            v[1].hypot(v[2])
        })
        .collect();
    let strongest = forces.iter().cloned().fold(0.0, f64::max);
    assert!(
        strongest <= 30.0 * (1.0 + 1e-12) && strongest > 29.9,
        "{strongest}"
    );
    cobot_ok(&["check", dir.join("study_walls-live.toml").to_str().unwrap()]);
}

#[test]
fn a_five_second_session_takes_five_seconds() {
    let dir = tmp("live-pacing");
    let live = Live::start(
        &dir,
        &["jib_wall", "--duration", "5", "--json"],
        Duration::from_secs(60),
    );
    let started = std::time::Instant::now();
    let (out, code) = live.wait();
    let wall = started.elapsed().as_secs_f64();
    assert_eq!(code, Some(0), "{out}");
    let p = &report(&out)["pacing"];
    let (sim, ran) = (
        p["simulated"].as_f64().unwrap(),
        p["wall"].as_f64().unwrap(),
    );
    println!(
        "pacing: {sim:.3} s simulated in {ran:.3} s ({wall:.3} s from the URL to the exit); largest lag {:.2} ms; {} of {} frames late; slowed {} times",
        p["max_lag"].as_f64().unwrap() * 1e3,
        p["late_frames"],
        p["frames"],
        p["slowed"]
    );
    assert!((sim - 5.0).abs() < 1e-9, "{sim}");
    // Never ahead of the clock; behind it only when it said so.
    assert!(ran >= 0.99 * sim, "{ran} s of wall time for {sim} s");
    if p["slowed"].as_u64() == Some(0) {
        assert!(
            ran <= 1.05 * sim,
            "{ran} s of wall time for {sim} s, and not slowed"
        );
    }
}

#[test]
fn a_world_the_physics_plant_cannot_run_is_refused() {
    let o = crate::common::cli::cobot(&["live", "unicycle_waypoints"]);
    let err = crate::common::cli::text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("physics plant") && err.contains("no physics model"),
        "{err}"
    );
}

/// A control period too short for this machine to step in real time (1 us,
/// where a period of this world costs a few): the loop slows time and says
/// so, and takes every step (every tenth logged). Long enough for two of the
/// pacing's one-second windows, so that a stall from a machine busy
/// elsewhere in the first does not leave it untold.
#[test]
fn a_loop_that_cannot_keep_up_slows_time_and_says_so() {
    let dir = tmp("live-slow");
    let live = Live::start(
        &dir,
        &[
            "study_walls",
            "--set",
            "sim.dt=0.000001",
            "--set",
            "sim.log_every=10",
            "--duration",
            "0.8",
            "--csv",
            "live.csv",
            "--json",
        ],
        Duration::from_secs(120),
    );
    let (out, code) = live.wait();
    assert_eq!(code, Some(0), "{out}");
    let r = report(&out);
    let p = &r["pacing"];
    println!("slow: {p}");
    assert!(p["slowed"].as_u64().unwrap() >= 1, "{p}");
    assert!(out.contains("could not keep up"), "{out}");
    // No step skipped: a row for every tenth of the 800 000 periods, and the
    // first, each with its own step number.
    let text = std::fs::read_to_string(dir.join("live.csv")).unwrap();
    let steps: Vec<u64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(steps, (0..=80_000).map(|k| 10 * k).collect::<Vec<u64>>());
    replays_the_same_rows(&dir, &r["segments"][0], "live.csv");
}
