//! A saved recording decoded back: the entity tree of docs/recordings.md, one error
//! sample per logged step equal to the CSV's, static data static, and the layout
//! sent with it.

use crate::common;

use re_chunk::Chunk;
use re_log_types::{LogMsg, StoreKind};
use std::collections::BTreeMap;
use std::process::Command;

fn tmp(name: &str) -> std::path::PathBuf {
    common::cli::scratch("recording").join(name)
}

struct Decoded {
    /// Chunks of the recording by entity path.
    chunks: BTreeMap<String, Vec<Chunk>>,
    blueprint_messages: usize,
}

fn decode(path: &std::path::Path) -> Decoded {
    let reader = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut chunks: BTreeMap<String, Vec<Chunk>> = BTreeMap::new();
    let mut blueprint_messages = 0;
    for msg in re_log_encoding::DecoderApp::decode_lazy(reader) {
        let msg = msg.expect("a valid .rrd");
        if msg.store_id().kind() == StoreKind::Blueprint {
            blueprint_messages += 1;
            continue;
        }
        if let LogMsg::ArrowMsg(_, arrow) = &msg {
            let chunk = Chunk::from_arrow_msg(arrow).unwrap();
            chunks
                .entry(chunk.entity_path().to_string())
                .or_default()
                .push(chunk);
        }
    }
    Decoded {
        chunks,
        blueprint_messages,
    }
}

/// Runs a world given as text, saving and decoding its recording; and its CSV.
fn run_world_text(text: &str, name: &str) -> (Decoded, std::path::PathBuf) {
    let world = tmp(&format!("{name}_world.toml"));
    std::fs::write(&world, text).unwrap();
    let (rrd, csv) = run_saved(world.to_str().unwrap(), name);
    (decode(&rrd), csv)
}

/// An entity's temporal D-vectors of one component, a batch per row.
fn vectors<const D: usize>(
    d: &Decoded,
    entity: &str,
    component: &'static str,
) -> Vec<Vec<[f32; D]>> {
    let id = re_chunk::ComponentIdentifier::from_static_str(component);
    d.chunks[entity]
        .iter()
        .filter(|c| !c.is_static())
        .flat_map(|c| {
            c.iter_slices::<[f32; D]>(id)
                .map(|s| s.to_vec())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// An entity's temporal 2D line strips, every strip of every row in order.
fn strips_2d(d: &Decoded, entity: &str) -> Vec<Vec<[f32; 2]>> {
    let id = re_chunk::ComponentIdentifier::from_static_str("LineStrips2D:strips");
    d.chunks
        .get(entity)
        .unwrap_or_else(|| panic!("no {entity}"))
        .iter()
        .filter(|c| !c.is_static())
        .flat_map(|c| {
            c.iter_component::<cobot::record::rerun::components::LineStrip2D>(id)
                .flat_map(|row| {
                    row.iter()
                        .map(|l| l.0.iter().map(|v| v.0).collect())
                        .collect::<Vec<Vec<[f32; 2]>>>()
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// How many rows an entity has, temporal or static.
fn rows_of(d: &Decoded, entity: &str, temporal: bool) -> usize {
    d.chunks
        .get(entity)
        .unwrap_or_else(|| {
            panic!(
                "no {entity}; have {:?}",
                d.chunks.keys().collect::<Vec<_>>()
            )
        })
        .iter()
        .filter(|c| c.is_static() != temporal)
        .map(|c| c.num_rows())
        .sum()
}

/// Each logged step's scalars of a plot group, by step.
fn scalars(chunks: &[Chunk]) -> Vec<(i64, Vec<f64>)> {
    let id = re_chunk::ComponentIdentifier::from_static_str("Scalars:scalars");
    let mut out = Vec::new();
    for c in chunks {
        let Some(steps) = c
            .timelines()
            .get(&re_chunk::TimelineName::from_static_str("step"))
        else {
            continue;
        };
        let steps = steps.times_raw().to_vec();
        let values: Vec<Vec<f64>> = c.iter_slices::<f64>(id).map(|s| s.to_vec()).collect();
        assert_eq!(steps.len(), values.len());
        out.extend(steps.into_iter().zip(values));
    }
    out.sort_by_key(|p| p.0);
    out
}

#[test]
fn a_saved_recording_holds_the_documented_entities_and_the_csv_values() {
    let (rrd, csv) = (tmp("jib.rrd"), tmp("jib.csv"));
    let o = Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args([
            "run",
            "scooter_shove",
            "--set",
            "sim.duration=1.0",
            "--save",
            rrd.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        !tmp("jib.partial.rrd").exists(),
        "the partial recording was not renamed"
    );
    let d = decode(&rrd);
    for entity in [
        "/world/file",
        "/world/settings",
        "/task/planned",
        "/task/traced",
        "/task/R",
        "/task/R_p",
        "/floor/chassis",
        "/floor/chassis/outline",
        "/floor/wheels",
        "/floor/handle_force",
        "/plots/error",
        "/plots/path",
        "/plots/steering/phi",
        "/plots/steering/rate",
        "/plots/steering/rate_measured",
        "/plots/slip",
        "/plots/force",
        "/plots/kinetic_energy",
        "/events",
    ] {
        assert!(
            d.chunks.contains_key(entity),
            "no entity {entity}; have {:?}",
            d.chunks.keys().collect::<Vec<_>>()
        );
    }
    for entity in [
        "/task/planned",
        "/world/file",
        "/world/settings",
        "/floor/chassis/outline",
    ] {
        assert!(
            d.chunks[entity].iter().all(|c| c.is_static()),
            "{entity} is not static"
        );
    }
    assert!(d.chunks["/plots/error"].iter().any(|c| !c.is_static()));
    assert!(
        d.blueprint_messages > 0,
        "no layout sent with the recording"
    );
    // One error sample per logged step, equal to the CSV's.
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let (i_step, i_err) = (
        header.iter().position(|h| *h == "step").unwrap(),
        header.iter().position(|h| *h == "err_norm").unwrap(),
    );
    let rows: Vec<(i64, f64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (v[i_step].parse().unwrap(), v[i_err].parse().unwrap())
        })
        .collect();
    // plots/error holds (err_norm, err_x, err_y, err_theta) per step, the
    // registry's order.
    let rec = scalars(&d.chunks["/plots/error"]);
    assert_eq!(
        rec.len(),
        rows.len(),
        "samples in the recording vs rows in the CSV"
    );
    for ((s1, e1), (s2, e2)) in rec.iter().zip(&rows) {
        assert_eq!(s1, s2);
        assert_eq!(e1.len(), 4);
        assert!((e1[0] - e2).abs() <= 1e-9, "step {s1}: {} vs {e2}", e1[0]);
    }
}

#[test]
fn spawn_without_a_viewer_and_a_bad_url_say_so_without_panicking() {
    let empty = tmp("empty_path");
    std::fs::create_dir_all(&empty).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args(["run", "jib_line", "--spawn"])
        .env("PATH", &empty)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("--spawn") && msg.contains("pip install rerun-sdk==0.36.3"),
        "{msg}"
    );
    assert!(!msg.contains("panicked"));
    // Asked to, the run goes on without the viewer and still saves.
    let rrd = tmp("optional.rrd");
    let o = Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args([
            "run",
            "jib_line",
            "--spawn",
            "--viewer-optional",
            "--save",
            rrd.to_str().unwrap(),
            "--quiet",
        ])
        .env("PATH", &empty)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("running on without it"));
    assert!(decode(&rrd).chunks.contains_key("/plots/error"));
    let o = Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args(["run", "jib_line", "--connect", "not a url"])
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("--connect") && msg.contains("not a Rerun viewer URL"),
        "{msg}"
    );
}

#[test]
fn a_sweep_recording_overlays_every_case_and_plots_the_metrics() {
    let rrd = tmp("sweep.rrd");
    let o = Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args([
            "sweep",
            "jib_circle",
            "--set",
            "sim.duration=3",
            "--vary",
            "model.rho=0.9:1.1:4",
            "--save",
            rrd.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = decode(&rrd);
    assert!(d.chunks["/sweep/planned"].iter().all(|c| c.is_static()));
    for i in 0..4 {
        assert!(
            d.chunks.contains_key(&format!("/sweep/cases/{i}")),
            "case {i} not drawn"
        );
    }
    let case = re_chunk::TimelineName::from_static_str("case");
    let samples: usize = d.chunks["/metrics/final_error"]
        .iter()
        .map(|c| c.timelines()[&case].times_raw().len())
        .sum();
    assert_eq!(samples, 4);
    assert!(d.chunks.contains_key("/params/model.rho"));
    assert!(d.blueprint_messages > 0);
}

#[test]
fn an_interrupted_run_keeps_a_readable_recording_and_a_partial_csv() {
    let (rrd, csv) = (tmp("int.rrd"), tmp("int.csv"));
    let child = Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args([
            "run",
            "scooter_push",
            "--set",
            "sim.duration=3000",
            "--save",
            rrd.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
            "--quiet",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run is under way (its partial CSV holds some 2000 rows of about
    // 200 bytes, more than the 1000 samples asserted below), then Ctrl-C it.
    let partial_csv = tmp("int.csv.partial");
    let started = std::time::Instant::now();
    while std::fs::metadata(&partial_csv)
        .map(|m| m.len() < 400_000)
        .unwrap_or(true)
    {
        assert!(started.elapsed().as_secs() < 60, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    let msg = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{msg}");
    assert!(
        msg.contains("interrupted")
            && msg.contains("int.csv.partial")
            && msg.contains("int.partial.rrd"),
        "{msg}"
    );
    assert!(
        !csv.exists() && !rrd.exists(),
        "an interrupted run left complete-looking files"
    );
    // The partial recording decodes, with the steps up to the interruption.
    let d = decode(&tmp("int.partial.rrd"));
    let n = scalars(&d.chunks["/plots/error"]).len();
    let rows = std::fs::read_to_string(&partial_csv)
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(
        n > 1000 && n <= rows + 1,
        "{n} recorded samples, {rows} CSV rows"
    );
}

#[test]
fn a_fault_and_its_response_are_in_the_recording() {
    let rrd = tmp("fault.rrd");
    let o = Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args([
            "run",
            "fault_sensor_nan",
            "--save",
            rrd.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = decode(&rrd);
    let mode = scalars(&d.chunks["/plots/mode"]);
    let held = mode.iter().filter(|(_, v)| v[0] > 0.5).count();
    assert!(
        (290..=400).contains(&held),
        "{held} held steps in the recording"
    );
    let id = re_chunk::ComponentIdentifier::from_static_str("TextLog:text");
    let texts: Vec<String> = d.chunks["/events"]
        .iter()
        .flat_map(|c| {
            c.iter_slices::<String>(id)
                .flat_map(|s| s.into_iter().map(|x| x.to_string()).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(
        texts
            .iter()
            .any(|t| t.contains("fault injected: steering sensor reads nan")),
        "{texts:?}"
    );
    assert!(
        texts.iter().any(|t| t.contains("holding the steering")),
        "{texts:?}"
    );
}

/// Runs a bundled world saving its recording and CSV under temporary names.
fn run_saved(world: &str, name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let (rrd, csv) = (tmp(&format!("{name}.rrd")), tmp(&format!("{name}.csv")));
    let o = Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args([
            "run",
            world,
            "--save",
            rrd.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (rrd, csv)
}

#[test]
fn a_fixture_run_records_its_walls_its_modes_and_its_switches() {
    let (rrd, csv) = run_saved("scooter_wall", "wall");
    let d = decode(&rrd);
    assert!(
        d.chunks
            .get("/floor/fixtures/walls/0")
            .is_some_and(|c| c.iter().all(|c| c.is_static())),
        "no static wall outline; have {:?}",
        d.chunks.keys().collect::<Vec<_>>()
    );
    // plots/mode holds (mode, fixture) per step, equal to the CSV's columns.
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (i_mode, i_fixture) = (col("mode"), col("fixture"));
    let csv_modes: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (v[i_mode].parse().unwrap(), v[i_fixture].parse().unwrap())
        })
        .collect();
    let recorded = scalars(&d.chunks["/plots/mode"]);
    assert_eq!(recorded.len(), csv_modes.len());
    for ((_, r), c) in recorded.iter().zip(&csv_modes) {
        assert_eq!((r[0], r[1]), *c);
    }
    assert!(csv_modes.contains(&(3.0, 0.0)) && csv_modes.contains(&(2.0, -1.0)));
    assert!(d.chunks.contains_key("/plots/penetration"));
    // Each switch is a line of the event log: count the text log rows.
    let rows: usize = d.chunks["/events"].iter().map(|c| c.num_rows()).sum();
    assert_eq!(rows, 4, "start, two switches and the end");
}

#[test]
fn a_payload_run_records_the_load_and_its_rope_beside_the_cart() {
    let (rrd, csv) = run_saved("jib_load", "load");
    let d = decode(&rrd);
    let rows = |e: &str| -> usize {
        d.chunks
            .get(e)
            .unwrap_or_else(|| panic!("no {e}; have {:?}", d.chunks.keys().collect::<Vec<_>>()))
            .iter()
            .map(|c| c.num_rows())
            .sum()
    };
    let cart = rows("/floor/cart");
    assert!(cart > 100, "{cart} floor rows");
    assert_eq!(rows("/floor/payload"), cart);
    assert_eq!(rows("/floor/payload/rope"), cart);
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(header.last(), Some(&"payload_swing"));
    let largest = text
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert!(largest > 0.05 && largest < 0.5, "largest swing {largest}");
}

#[test]
fn a_run_against_an_obstacle_marks_its_contacts_on_the_floor() {
    let (d, csv) = run_world_text(common::PUSH_INTO_BOX, "contact");
    let rows = |e: &str, temporal: bool| rows_of(&d, e, temporal);
    // One row per floor row, empty before the chassis reaches the box; the marks'
    // style is static.
    assert_eq!(rows("/floor/contacts", true), rows("/floor/chassis", true));
    assert!(rows("/floor/contacts", false) >= 1);
    // The CSV says when it touched: the recording has rows then.
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == "contact").unwrap();
    let touching = text
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(i).unwrap() != "0")
        .count();
    assert!(touching > 1000, "{touching} rows touching");
    // The marks sit on the box's face (y = 0.5), one every floor row while touching.
    let marks = vectors::<2>(&d, "/floor/contacts", "Points2D:positions");
    let marked: Vec<&[f32; 2]> = marks.iter().flatten().collect();
    assert!(marks.iter().all(|m| m.len() <= 1));
    assert!(
        marked.len().abs_diff(touching / 10) <= 2,
        "{} marks for {touching} rows touching",
        marked.len()
    );
    assert!(
        marked
            .iter()
            .all(|p| (p[1] - 0.5).abs() < 2e-3 && p[0].abs() < 1.0),
        "{marked:?}"
    );
}

#[test]
fn an_obstacle_that_moves_is_drawn_where_it_is() {
    let (d, _) = run_world_text(common::JIB_PUSHES_BALL, "ball");
    let rows = |e: &str, temporal: bool| rows_of(&d, e, temporal);
    // The outline once (static, where the ball started), carried by a transform
    // at every floor row.
    assert!(rows("/floor/obstacles/0", false) >= 1);
    assert_eq!(rows("/floor/obstacles/0", true), rows("/floor/cart", true));
    let last = vectors::<3>(&d, "/floor/obstacles/0", "Transform3D:translation")
        .into_iter()
        .filter_map(|s| s.first().copied())
        .next_back()
        .expect("translations");
    // Struck at 0.55 m/s and pushed with 10 N against the floor's 14.7 N of grip
    // (the default floor_mu), the ball slides 0.28 m along +x and stops.
    assert!(
        last[0] > 0.25 && last[0] < 0.3 && last[1].abs() < 1e-6,
        "{last:?}"
    );
}

#[test]
fn each_series_of_a_plot_group_has_its_own_colour() {
    let (rrd, _) = run_saved("scooter_push", "colours");
    let d = decode(&rrd);
    let id = re_chunk::ComponentIdentifier::from_static_str("SeriesLines:colors");
    let mut groups = 0;
    for entity in [
        "/plots/slip",
        "/plots/force",
        "/plots/steering/phi",
        "/plots/error",
    ] {
        let colours: Vec<u32> = d.chunks[entity]
            .iter()
            .filter(|c| c.is_static())
            .flat_map(|c| {
                c.iter_slices::<u32>(id)
                    .flat_map(|s| s.to_vec())
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut distinct = colours.clone();
        distinct.sort_unstable();
        distinct.dedup();
        // Three CVTs (slip, force, angle), or three coordinates and the norm.
        assert!(colours.len() >= 3, "{entity}: {colours:?}");
        assert_eq!(distinct.len(), colours.len(), "{entity}: {colours:?}");
        groups += 1;
    }
    assert_eq!(groups, 4);
}

#[test]
fn a_person_who_reacts_is_recorded_with_the_intent_beside_the_handle() {
    let (rrd, csv) = run_saved("study_free", "person");
    let d = decode(&rrd);
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    // Each plot of the handle against the intent holds the CSV's two columns.
    let mut compared = 0;
    for (entity, a, b) in [
        ("/plots/person/x", "hand_x", "intent_x"),
        ("/plots/person/y", "hand_y", "intent_y"),
        ("/plots/person/passivity", "human_work", "passivity_margin"),
    ] {
        let recorded = scalars(&d.chunks[entity]);
        assert_eq!(recorded.len(), rows.len(), "{entity}");
        for ((_, r), c) in recorded.iter().zip(&rows) {
            assert_eq!((r[0], r[1]), (c[col(a)], c[col(b)]), "{entity}");
            compared += 1;
        }
    }
    assert_eq!(compared, 3 * 7001);
    // The intended path is drawn once; the intended hand moves on the floor.
    assert!(rows_of(&d, "/floor/intent/path", false) >= 1);
    let intent = vectors::<2>(&d, "/floor/intent", "Points2D:positions");
    assert_eq!(intent.len(), rows_of(&d, "/floor/chassis", true));
    let last = intent.last().unwrap()[0];
    assert_eq!((last[0], last[1]), (3.0, 0.0));
}

#[test]
fn the_floor_plan_is_2d_in_metres_flipped_to_read_y_up() {
    let (rrd, csv) = run_saved("scooter_wall", "plan");
    let d = decode(&rrd);
    // `floor` carries the flip of y (the 2D view draws y downward).
    let id = re_chunk::ComponentIdentifier::from_static_str("Transform3D:scale");
    let scales: Vec<[f32; 3]> = d.chunks["/floor"]
        .iter()
        .filter(|c| c.is_static())
        .flat_map(|c| {
            c.iter_slices::<[f32; 3]>(id)
                .flat_map(|s| s.to_vec())
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(scales, vec![[1.0, -1.0, 1.0]]);
    // The traced path and the planned path where the reference went, 2D, in metres:
    // the last strip ends where the CSV's last row is.
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let mut compared = 0;
    for (entity, x, y) in [
        ("/floor/traced", "x", "y"),
        ("/floor/planned", "ref_x", "ref_y"),
    ] {
        let end = strips_2d(&d, entity)
            .pop()
            .unwrap_or_else(|| panic!("no strip in {entity}"));
        let p = end.last().unwrap();
        let want = [last[col(x)] as f32, last[col(y)] as f32];
        assert!(
            (p[0] - want[0]).abs() < 2e-3 && (p[1] - want[1]).abs() < 2e-3,
            "{entity}: {p:?} against {want:?}"
        );
        compared += 1;
    }
    assert_eq!(compared, 2);
}

/// A serial arm's floor view draws its links: each drawn row a strip from the
/// base through every joint to the end effector, the links their true lengths,
/// the strip's end the arm's end effector there.
#[test]
fn an_arm_run_draws_its_links_on_the_floor() {
    let (rrd, _) = run_saved("arm3_line", "arm3");
    let d = decode(&rrd);
    let arms = strips_2d(&d, "/floor/arm");
    let tips = vectors::<2>(&d, "/floor/cobot", "Points2D:positions");
    assert!(arms.len() > 100, "{} rows", arms.len());
    assert_eq!(arms.len(), tips.len());
    let mut compared = 0;
    for (arm, tip) in arms.iter().zip(&tips) {
        assert_eq!(arm.len(), 4, "base, two joints and the end effector");
        assert_eq!(arm[0], [0.0, 0.0]);
        for (k, length) in [0.5f32, 0.4, 0.2].iter().enumerate() {
            let d =
                ((arm[k + 1][0] - arm[k][0]).powi(2) + (arm[k + 1][1] - arm[k][1]).powi(2)).sqrt();
            assert!((d - length).abs() < 1e-5, "link {k}: {d}");
        }
        let end = arm[3];
        assert!((end[0] - tip[0][0]).abs() < 1e-5 && (end[1] - tip[0][1]).abs() < 1e-5);
        compared += 1;
    }
    assert_eq!(compared, arms.len());
}

/// The views of a recording's default layout: (kind, origin, name), decoded
/// from its blueprint.
fn views(rrd: &std::path::Path) -> Vec<(String, String, String)> {
    let reader = std::io::BufReader::new(std::fs::File::open(rrd).unwrap());
    let text = |chunk: &Chunk, component: &'static str| -> String {
        let id = re_chunk::ComponentIdentifier::from_static_str(component);
        chunk
            .iter_slices::<String>(id)
            .flatten()
            .map(|s| s.as_str().to_string())
            .last()
            .unwrap_or_default()
    };
    let mut views = Vec::new();
    for msg in re_log_encoding::DecoderApp::decode_lazy(reader) {
        let msg = msg.unwrap();
        if msg.store_id().kind() != StoreKind::Blueprint {
            continue;
        }
        if let LogMsg::ArrowMsg(_, arrow) = &msg {
            let chunk = Chunk::from_arrow_msg(arrow).unwrap();
            let path = chunk.entity_path().to_string();
            if path.starts_with("/view/") && !path.ends_with("/ViewContents") {
                views.push((
                    text(&chunk, "ViewBlueprint:class_identifier"),
                    text(&chunk, "ViewBlueprint:space_origin"),
                    text(&chunk, "ViewBlueprint:display_name"),
                ));
            }
        }
    }
    views
}

#[test]
fn each_world_s_layout_shows_what_it_is_about() {
    // (world, what its layout must show beyond every world's plots)
    let cases: [(&str, &[&str]); 7] = [
        ("jib_line", &[]),
        ("scooter_helix", &["/task"]),
        ("arm4_paper", &["/task", "/plots/joints"]),
        ("jib_load", &["/plots/kinetic_energy", "/plots/payload"]),
        (
            "scooter_obstacle",
            &[
                "/plots/contact/force",
                "/plots/contact/clearance",
                "/plots/mode",
                "/plots/penetration",
            ],
        ),
        (
            "study_walls",
            &[
                "/plots/person/x",
                "/plots/person/passivity",
                "/plots/penetration",
            ],
        ),
        ("fault_servo_stuck", &["/plots/mode", "/plots/slip"]),
    ];
    for (world, must) in cases {
        let (rrd, _) = run_saved(world, &format!("layout_{world}"));
        let views = views(&rrd);
        let origins: Vec<&str> = views.iter().map(|(_, o, _)| o.as_str()).collect();
        for o in [
            "/plots/error",
            "/plots/steering/phi",
            "/plots/steering",
            "/events",
            "/",
        ] {
            assert!(origins.contains(&o), "{world}: no view of {o}: {origins:?}");
        }
        for o in must {
            assert!(origins.contains(o), "{world}: no view of {o}: {origins:?}");
        }
        // Two task coordinates are the floor plan: no 3D view of a flat line.
        let three_d = views.iter().filter(|(k, ..)| k == "3D").count();
        let coordinates = if world.starts_with("jib") { 2 } else { 3 };
        assert_eq!(three_d, usize::from(coordinates >= 3), "{world}: {views:?}");
        // A world without a payload, obstacles or a person has no view of them.
        for (o, has) in [
            ("/plots/payload", world == "jib_load"),
            // study_walls' box is a real obstacle too.
            (
                "/plots/contact/force",
                matches!(world, "scooter_obstacle" | "study_walls"),
            ),
            ("/plots/person/x", world == "study_walls"),
            ("/plots/joints", world == "arm4_paper"),
        ] {
            assert_eq!(origins.contains(&o), has, "{world}: {o}");
        }
        // No view is empty: something is logged under every view's origin.
        let d = decode(&rrd);
        for o in &origins {
            let under = |p: &String| p.starts_with(o) || *o == "/";
            assert!(
                d.chunks.keys().any(under),
                "{world}: nothing logged under {o}"
            );
        }
    }
}

/// Every entity the registry of columns plots in a world is shown by a view of
/// its default layout, on every bundled world and both plants (a tenth of a
/// second of each where that is a valid run, enough to write the blueprint
/// and the plots).
#[test]
fn every_plotted_column_has_a_view_in_each_world_s_layout() {
    let mut checked = 0;
    for (world, _) in cobot::world::bundled::WORLDS {
        let mut plants = 0;
        for plant in ["kinematic", "physics"] {
            let plant_set = ("sim.plant".to_string(), format!("\"{plant}\""));
            let short = ("sim.duration".to_string(), "0.1".to_string());
            // A tenth of a second, or the whole run where a fault starts later.
            let (w, duration) = match cobot::world::load(world, &[plant_set.clone(), short.clone()])
            {
                Ok(w) => (w, "0.1".to_string()),
                Err(_) => match cobot::world::load(world, std::slice::from_ref(&plant_set)) {
                    Ok(w) => {
                        let d = w.spec.sim.duration.to_string();
                        (w, d)
                    }
                    Err(_) => continue, // a world this plant cannot run
                },
            };
            let Ok(scenario) = w.build() else { continue };
            let plotted: Vec<&str> = cobot::each_scenario!(scenario, s => {
                s.coordinates()
                    .plots(s.fixtures.is_some(), !s.faults.faults.is_empty())
                    .iter()
                    .map(|p| p.entity)
                    .collect()
            });
            let rrd = tmp(&format!("plotted-{world}-{plant}.rrd"));
            let o = Command::new(env!("CARGO_BIN_EXE_cobot"))
                .args(["run", world, "--plant", plant, "--set"])
                .arg(format!("sim.duration={duration}"))
                .args(["--save", rrd.to_str().unwrap(), "--quiet"])
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{world} {plant}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let views = views(&rrd);
            let logged = decode(&rrd);
            for e in &plotted {
                let path = format!("/{e}");
                assert!(
                    views.iter().any(|(kind, origin, _)| kind == "TimeSeries"
                        && (path == *origin || path.starts_with(&format!("{origin}/")))),
                    "{world} {plant}: {e} is plotted but in no view: {views:?}"
                );
                assert!(
                    logged.chunks.contains_key(&path),
                    "{world} {plant}: {e} not logged"
                );
            }
            // And every time-series view shows something the world plots.
            for (kind, origin, name) in &views {
                if kind == "TimeSeries" {
                    assert!(
                        logged.chunks.keys().any(|k| k.starts_with(origin.as_str())),
                        "{world} {plant}: the view {name} ({origin}) is empty"
                    );
                }
            }
            checked += 1;
            plants += 1;
        }
        assert!(plants > 0, "{world} runs on neither plant");
    }
    println!("plotted columns: {checked} world and plant pairs checked");
}

/// docs/performance.md measures the recording before any byte is encoded
/// with a build of `benches/recording_discard_sink.patch`: the patch still
/// applies to the code it names.
#[test]
fn the_discard_sink_patch_applies() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = std::process::Command::new("git")
        .args(["apply", "--check", "benches/recording_discard_sink.patch"])
        .current_dir(root)
        .output()
        .expect("git runs");
    assert!(
        out.status.success(),
        "the patch no longer applies: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}
