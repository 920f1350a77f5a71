//! Static figures read back: the SVG's series are where the CSV's numbers are
//! (pixels mapped to data through the axis ticks), named, one per series; the
//! charts a run and a sweep give; and bad input refused with nothing written.

use crate::common;

use common::cli::{cobot, cobot_ok, text, tmp};

/// A `<text>` element: where it is, how it is anchored, what it says.
struct Label {
    x: f64,
    y: f64,
    anchor: String,
    body: String,
}

fn attribute(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    Some(tag[start..start + tag[start..].find('"')?].to_string())
}

fn labels(svg: &str) -> Vec<Label> {
    svg.split("<text")
        .skip(1)
        .map(|t| {
            let head = &t[..t.find('>').unwrap()];
            let body = t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()].trim();
            Label {
                x: attribute(head, "x").unwrap().parse().unwrap(),
                y: attribute(head, "y").unwrap().parse().unwrap(),
                anchor: attribute(head, "text-anchor").unwrap_or_default(),
                body: body.to_string(),
            }
        })
        .collect()
}

/// Every polyline: its stroke colour and its points in pixels.
fn polylines(svg: &str) -> Vec<(String, Vec<(f64, f64)>)> {
    svg.split("<polyline")
        .skip(1)
        .map(|p| {
            let head = &p[..p.find("/>").unwrap()];
            let points = attribute(head, "points")
                .unwrap()
                .split_whitespace()
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect();
            (attribute(head, "stroke").unwrap(), points)
        })
        .collect()
}

/// The linear map from an axis's value to pixels, fitted to its numeric tick
/// labels (the x axis: centred labels on one line; the y axis: right-aligned
/// labels in one column), and the pixels its ticks span.
fn axis(labels: &[Label], horizontal: bool) -> (f64, f64, f64) {
    let numeric: Vec<&Label> = labels
        .iter()
        .filter(|l| l.body.parse::<f64>().is_ok())
        .filter(|l| l.anchor == if horizontal { "middle" } else { "end" })
        .collect();
    // The ticks of one axis share a line (x) or a column (y).
    let key = |l: &&Label| if horizontal { l.y } else { l.x };
    let mut lines: Vec<f64> = numeric.iter().map(key).collect();
    lines.sort_by(f64::total_cmp);
    lines.dedup();
    let line = lines
        .iter()
        .max_by_key(|v| numeric.iter().filter(|l| key(l) == **v).count())
        .unwrap();
    let ticks: Vec<(f64, f64)> = numeric
        .iter()
        .filter(|l| key(l) == *line)
        .map(|l| (l.body.parse().unwrap(), if horizontal { l.x } else { l.y }))
        .collect();
    assert!(ticks.len() >= 3, "{} ticks", ticks.len());
    // Least squares: pixel = a + b value.
    let n = ticks.len() as f64;
    let (sv, sp) = ticks
        .iter()
        .fold((0.0, 0.0), |(a, b), t| (a + t.0, b + t.1));
    let (mv, mp) = (sv / n, sp / n);
    let b = ticks.iter().map(|t| (t.0 - mv) * (t.1 - mp)).sum::<f64>()
        / ticks.iter().map(|t| (t.0 - mv).powi(2)).sum::<f64>();
    let (lo, hi) = range(&ticks.iter().map(|t| t.1).collect::<Vec<_>>());
    (mp - b * mv, b, hi - lo)
}

fn csv_columns(path: &std::path::Path, names: &[&str]) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at: Vec<usize> = names
        .iter()
        .map(|n| header.iter().position(|h| h == n).unwrap())
        .collect();
    let mut out = vec![Vec::new(); names.len()];
    for l in lines {
        let cells: Vec<&str> = l.split(',').collect();
        for (k, i) in at.iter().enumerate() {
            out[k].push(cells[*i].parse().unwrap_or(f64::NAN));
        }
    }
    out
}

fn range(v: &[f64]) -> (f64, f64) {
    v.iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        })
}

/// The figure's series of colour `stroke` with more than the legend's 2 points.
fn series<'a>(lines: &'a [(String, Vec<(f64, f64)>)], stroke: &str) -> Vec<&'a Vec<(f64, f64)>> {
    lines
        .iter()
        .filter(|(s, p)| s == stroke && p.len() > 2)
        .map(|(_, p)| p)
        .collect()
}

/// `cobot run WORLD --csv CSV --quiet`.
fn run_to_csv(world: &str, csv: &std::path::Path) {
    cobot_ok(&["run", world, "--csv", csv.to_str().unwrap(), "--quiet"]);
}

/// `cobot plot CSV -o SVG --panel PANEL`: the figure's text and its labels.
fn plot_panel(csv: &std::path::Path, svg: &std::path::Path, panel: &str) -> (String, Vec<Label>) {
    plot_panel_with(csv, svg, panel, &[])
}

/// The same with more arguments.
fn plot_panel_with(
    csv: &std::path::Path,
    svg: &std::path::Path,
    panel: &str,
    more: &[&str],
) -> (String, Vec<Label>) {
    let mut args = vec![
        "plot",
        csv.to_str().unwrap(),
        "-o",
        svg.to_str().unwrap(),
        "--panel",
        panel,
    ];
    args.extend_from_slice(more);
    cobot_ok(&args);
    let s = std::fs::read_to_string(svg).unwrap();
    let l = labels(&s);
    (s, l)
}

/// `(r, g, b)` as the SVG writes it.
fn hex(c: (u8, u8, u8)) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

#[test]
fn the_floor_plan_draws_the_traced_path_where_the_csv_has_it() {
    let (csv, svg) = (tmp("plot_jib.csv"), tmp("plot_floor.svg"));
    cobot_ok(&["run", "jib_line", "--csv", csv.to_str().unwrap(), "--quiet"]);
    let (s, l) = plot_panel(&csv, &svg, "floor");
    for name in ["planned (visited)", "traced", "x [m]", "y [m]"] {
        assert!(l.iter().any(|t| t.body == name), "no label {name}");
    }
    let lines = polylines(&s);
    let [x, y, rx, ry] = &csv_columns(&csv, &["x", "y", "ref_x", "ref_y"])[..] else {
        unreachable!()
    };
    let rows = x.len();
    let (ax, bx, nx) = axis(&l, true);
    let (ay, by, ny) = axis(&l, false);
    // One scale on both axes (pixels per metre; y grows down the page), to the
    // ticks' whole pixels: a pixel over the span of each axis's ticks.
    assert!(
        (bx + by).abs() / bx < 1.0 / nx + 1.0 / ny,
        "{bx} px/m across, {by} up"
    );
    let mut compared = 0;
    for (stroke, (cx, cy)) in [
        (hex(cobot::figures::colour(0, true)), (rx, ry)),
        (hex(cobot::figures::colour(1, true)), (x, y)),
    ] {
        let drawn = series(&lines, &stroke);
        assert_eq!(drawn.len(), 1, "{stroke}");
        let p = drawn[0];
        assert_eq!(p.len(), cobot::figures::kept(rows).count());
        // The drawn extent, back in metres, is the CSV's to a pixel.
        let px = range(&p.iter().map(|q| (q.0 - ax) / bx).collect::<Vec<_>>());
        let py = range(&p.iter().map(|q| (q.1 - ay) / by).collect::<Vec<_>>());
        let (dx, dy) = (range(cx), range(cy));
        let pixel = 1.0 / bx.abs();
        for (a, b) in [(px.0, dx.0), (px.1, dx.1), (py.0, dy.0), (py.1, dy.1)] {
            assert!((a - b).abs() < 1.5 * pixel, "drawn {a} m, CSV {b} m");
            compared += 1;
        }
    }
    eprintln!(
        "{rows} rows, {bx:.3} and {:.3} px/m, {compared} extents compared",
        -by
    );
    assert_eq!(compared, 8);
}

#[test]
fn a_run_gives_the_papers_charts_and_the_physics_plant_adds_slip() {
    let mut counted = 0;
    for (world, charts) in [
        (
            "scooter_helix",
            vec![
                "(Figs. 8, 9)",
                "|dR| against",
                "(Fig. 10)",
                "Steering angles",
                "Steering rates",
                "(Fig. 11)",
            ],
        ),
        (
            "scooter_push",
            vec!["(Figs. 8, 9)", "(Fig. 10)", "Lateral slip"],
        ),
        (
            "jib_circle",
            vec!["(Figs. 8, 9)", "|dR| against", "Steering angles"],
        ),
    ] {
        let svg = tmp(&format!("plot_{world}.svg"));
        cobot_ok(&["run", world, "--plot", svg.to_str().unwrap(), "--quiet"]);
        let s = std::fs::read_to_string(&svg).unwrap();
        for c in charts {
            assert!(s.contains(c), "{world}: no chart {c}");
            counted += 1;
        }
        // The temporary CSV the figure was drawn from is gone.
        assert!(!svg.with_extension("svg.csv").exists());
        let has_slip = s.contains("Lateral slip");
        assert_eq!(has_slip, world == "scooter_push", "{world}");
        // The task path in (x, y, theta) where the heading turns: the helix, not
        // scooter_push's translation round its circle.
        assert_eq!(s.contains("(Fig. 11)"), world == "scooter_helix", "{world}");
    }
    assert_eq!(counted, 12);
}

#[test]
fn a_sweep_plots_each_metric_against_the_varied_value_one_line_per_other_value() {
    let (csv, svg) = (tmp("plot_sweep.csv"), tmp("plot_sweep.svg"));
    cobot_ok(&[
        "sweep",
        "jib_line",
        "--vary",
        "model.rho=0.9:1.1:5",
        "--vary",
        "controller.lambda=[1.5, 2]",
        "--csv",
        csv.to_str().unwrap(),
        "--quiet",
    ]);
    let (s, l) = plot_panel(&csv, &svg, "settling_pathlength");
    for name in [
        "controller.lambda = 1.5",
        "controller.lambda = 2",
        "model.rho",
    ] {
        assert!(l.iter().any(|t| t.body == name), "no label {name}");
    }
    let [rho, lambda, settle] = &csv_columns(
        &csv,
        &["model.rho", "controller.lambda", "settling_pathlength"],
    )[..] else {
        unreachable!()
    };
    let (ax, bx, _) = axis(&l, true);
    let (ay, by, _) = axis(&l, false);
    let lines = polylines(&s);
    let mut compared = 0;
    for (k, value) in [1.5, 2.0].iter().enumerate() {
        let drawn = series(&lines, &hex(cobot::figures::colour(k, false)));
        assert_eq!(drawn.len(), 1);
        let cases: Vec<(f64, f64)> = (0..rho.len())
            .filter(|&i| lambda[i] == *value)
            .map(|i| (rho[i], settle[i]))
            .collect();
        assert_eq!((drawn[0].len(), cases.len()), (5, 5));
        // Each case's point, in order of rho, to a pixel.
        for (p, c) in drawn[0].iter().zip(&cases) {
            assert!((p.0 - (ax + bx * c.0)).abs() <= 1.5, "{p:?} {c:?}");
            assert!((p.1 - (ay + by * c.1)).abs() <= 1.5, "{p:?} {c:?}");
            compared += 1;
        }
    }
    assert_eq!(compared, 10);
    // A metric the sweep did not change has no chart.
    let o = cobot(&[
        "plot",
        csv.to_str().unwrap(),
        "-o",
        svg.to_str().unwrap(),
        "--panel",
        "skids",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("no chart `skids`"), "{}", text(&o));
}

#[test]
fn bad_input_to_plot_is_refused_with_nothing_written() {
    let good = tmp("plot_good.csv");
    let o = cobot(&[
        "run",
        "jib_line",
        "--csv",
        good.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success());
    let broken = tmp("plot_broken.csv");
    let mut t = std::fs::read_to_string(&good).unwrap();
    t.push_str("1,2,zz\n");
    std::fs::write(&broken, &t).unwrap();
    let lines = t.lines().count();
    let out = tmp("plot_never.svg");
    let mut refused = 0;
    for (args, says) in [
        (
            vec!["plot", "/nonexistent/run.csv", "-o"],
            "/nonexistent/run.csv: cannot read".to_string(),
        ),
        (
            vec!["plot", broken.to_str().unwrap(), "-o"],
            format!("plot_broken.csv:{lines}:"),
        ),
        (
            vec!["plot", good.to_str().unwrap(), "--panel", "nope", "-o"],
            "no chart `nope`".into(),
        ),
    ] {
        let mut a = args.clone();
        a.push(out.to_str().unwrap());
        let o = cobot(&a);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(&says), "{says}: {}", text(&o));
        assert!(!out.exists() && !out.with_extension("svg.partial").exists());
        refused += 1;
    }
    // SVG or PNG, checked before a run starts.
    let pdf = tmp("plot_fig.pdf");
    for args in [
        vec!["plot", good.to_str().unwrap(), "-o", pdf.to_str().unwrap()],
        vec!["run", "jib_line", "--plot", pdf.to_str().unwrap()],
    ] {
        let o = cobot(&args);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            text(&o).contains("a figure is FIG.svg or FIG.png"),
            "{}",
            text(&o)
        );
        assert!(!pdf.exists());
        refused += 1;
    }
    assert_eq!(refused, 5);
}

#[test]
fn a_png_figure_is_the_same_layout_drawn_in_pixels_and_the_same_bytes_twice() {
    let (a, b) = (tmp("plot_a.png"), tmp("plot_b.png"));
    for out in [&a, &b] {
        cobot_ok(&[
            "run",
            "jib_line",
            "--plot",
            out.to_str().unwrap(),
            "--quiet",
        ]);
    }
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(bytes, std::fs::read(&b).unwrap());
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    // Five charts, three to a row, as the SVG lays them out.
    let (w, h) = cobot::figures::PANEL;
    assert_eq!((info.width, info.height), (3 * w, 2 * h + 40));
    let count = |c: (u8, u8, u8), x0: u32, x1: u32, y0: u32, y1: u32| {
        let mut n = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let i = 3 * (y * info.width + x) as usize;
                n += usize::from((pixels[i], pixels[i + 1], pixels[i + 2]) == c);
            }
        }
        n
    };
    // The floor plan (the first chart) draws the traced path in its colour and
    // the planned one in grey; the blank sixth place draws nothing.
    let traced = count(cobot::figures::colour(1, true), 0, w, 40, 40 + h);
    let planned = count(cobot::figures::colour(0, true), 0, w, 40, 40 + h);
    let empty = count((255, 255, 255), 2 * w, 3 * w, 40 + h, 40 + 2 * h);
    eprintln!("traced {traced} px, planned {planned} px, the empty place {empty} px white");
    assert!(traced > 500 && planned > 100, "{traced} {planned}");
    assert_eq!(empty as u32, w * h);
}

#[test]
fn several_runs_draw_over_each_other_with_what_they_share_drawn_once() {
    let (free, guide) = (tmp("free.csv"), tmp("guide.csv"));
    for (world, csv) in [("study_free", &free), ("study_guide", &guide)] {
        cobot_ok(&["run", world, "--csv", csv.to_str().unwrap(), "--quiet"]);
    }
    let svg = tmp("plot_overlay.svg");
    cobot_ok(&[
        "plot",
        free.to_str().unwrap(),
        guide.to_str().unwrap(),
        "-o",
        svg.to_str().unwrap(),
        "--panel",
        "person",
    ]);
    let s = std::fs::read_to_string(&svg).unwrap();
    let l = labels(&s);
    // The same person means the same path: one intent, two handles.
    for name in ["intent", "free: handle", "guide: handle"] {
        assert!(l.iter().any(|t| t.body == name), "no label {name}");
    }
    assert!(!l.iter().any(|t| t.body.ends_with(": intent")));
    let lines = polylines(&s);
    let drawn = lines.iter().filter(|(_, p)| p.len() > 2).count();
    assert_eq!(drawn, 3);
    // The handles differ as the study says: the guide keeps the handle nearer the
    // intended path.
    let rms = |csv: &std::path::Path| {
        let e = &csv_columns(csv, &["path_error"])[0];
        (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt()
    };
    assert!(rms(&guide) < rms(&free), "{} {}", rms(&guide), rms(&free));
    // A sweep's CSV is not drawn with a run's.
    let sweep = tmp("plot_overlay_sweep.csv");
    cobot_ok(&[
        "sweep",
        "jib_line",
        "--vary",
        "model.rho=[0.9, 1.0]",
        "--csv",
        sweep.to_str().unwrap(),
        "--quiet",
    ]);
    let o = cobot(&[
        "plot",
        free.to_str().unwrap(),
        sweep.to_str().unwrap(),
        "-o",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("a sweep's CSV is drawn alone"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_world_s_own_panels_draw_its_columns() {
    // (world, an override, panel, the CSV column it draws). Without its wall
    // scooter_obstacle is pushed onto its box: a contact force to draw.
    let no_wall = "fixtures.walls=[]";
    for (world, set, panel, column) in [
        ("jib_load", "sim.seed=0", "payload", "payload_swing"),
        ("scooter_payload", "sim.seed=0", "payload", "payload_slide"),
        ("scooter_obstacle", no_wall, "contact", "contact_force"),
        ("scooter_obstacle", "sim.seed=0", "clearance", "clearance"),
    ] {
        let (csv, svg) = (
            tmp(&format!("own_{world}_{panel}.csv")),
            tmp(&format!("own_{world}_{panel}.svg")),
        );
        cobot_ok(&[
            "run",
            world,
            "--set",
            set,
            "--csv",
            csv.to_str().unwrap(),
            "--quiet",
        ]);
        let (s, l) = plot_panel(&csv, &svg, panel);
        assert!(
            l.iter().any(|t| t.body == column),
            "{world} {panel}: no legend {column}"
        );
        let [t, v] = &csv_columns(&csv, &["t", column])[..] else {
            unreachable!()
        };
        let lines = polylines(&s);
        // A chart of one series draws it in the palette's first colour.
        let drawn = series(&lines, &hex(cobot::figures::colour(0, false)));
        assert_eq!(drawn.len(), 1, "{world} {panel}");
        let p = drawn[0];
        assert_eq!(
            p.len(),
            cobot::figures::kept(t.len()).count(),
            "{world} {panel}"
        );
        // The drawn extent, back in the column's unit, is the CSV's to a pixel.
        let (ay, by, _) = axis(&l, false);
        let py = range(&p.iter().map(|q| (q.1 - ay) / by).collect::<Vec<_>>());
        // Of the rows drawn (every k-th past 4000, and the last).
        let dv = range(
            &cobot::figures::kept(v.len())
                .map(|i| v[i])
                .collect::<Vec<_>>(),
        );
        let pixel = 1.0 / by.abs();
        assert!(dv.1 > dv.0, "{world} {column}: flat");
        for (a, b) in [(py.0, dv.0), (py.1, dv.1)] {
            assert!(
                (a - b).abs() < 1.5 * pixel,
                "{world} {panel}: drawn {a}, CSV {b}"
            );
        }
    }
}

/// With the world the run ran in, the floor chart draws its real obstacle
/// (a filled polygon at the box's corners) and its virtual wall (dashes 5 cm
/// outside the box, on every side), each to a pixel and a half; without it,
/// neither.
#[test]
fn the_floor_plan_draws_the_world_s_obstacles_and_walls() {
    let (csv, svg) = (tmp("plot_scenery.csv"), tmp("plot_scenery.svg"));
    run_to_csv("study_walls", &csv);
    let (bare, _) = plot_panel(&csv, &svg, "floor");
    let (fill, wall) = (
        hex(cobot::figures::OBSTACLE_FILL),
        hex(cobot::figures::WALL_STROKE),
    );
    let filled = format!("fill=\"{fill}\"");
    assert!(!bare.contains(&filled) && !bare.contains(&wall));
    let (s, l) = plot_panel_with(&csv, &svg, "floor", &["--world", "study_walls"]);
    assert!(l.iter().any(|t| t.body == "virtual wall"));
    let (ax, bx, _) = axis(&l, true);
    let (ay, by, _) = axis(&l, false);
    let metres = |q: &(f64, f64)| ((q.0 - ax) / bx, (q.1 - ay) / by);
    let pixel = 1.5 / bx.abs();
    // The box: centre (1.5, 0), half extents 0.2.
    let polygons: Vec<&str> = s
        .split("<polygon")
        .skip(1)
        .filter(|p| p.contains(&filled))
        .collect();
    assert_eq!(polygons.len(), 1);
    let corners: Vec<(f64, f64)> = attribute(polygons[0], "points")
        .unwrap()
        .split_whitespace()
        .map(|xy| {
            let (x, y) = xy.split_once(',').unwrap();
            metres(&(x.parse().unwrap(), y.parse().unwrap()))
        })
        .collect();
    for (x, y) in &corners {
        assert!(
            ((x - 1.5).abs() - 0.2).abs() < pixel && (y.abs() - 0.2).abs() < pixel,
            "({x}, {y}) is not a corner of the box"
        );
    }
    // The wall: the box grown by its 5 cm margin (corners rounded by it), so
    // each point lies 5 cm from the box; all but the legend's one dash.
    let from_box = |(x, y): (f64, f64)| {
        let (dx, dy) = (((x - 1.5).abs() - 0.2).max(0.0), (y.abs() - 0.2).max(0.0));
        dx.hypot(dy)
    };
    let points: Vec<(f64, f64)> = polylines(&s)
        .into_iter()
        .filter(|(stroke, _)| *stroke == wall)
        .flat_map(|(_, p)| p.iter().map(metres).collect::<Vec<_>>())
        .collect();
    let on: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| (from_box(*p) - 0.05).abs() < pixel)
        .collect();
    assert_eq!(
        points.len() - on.len(),
        2,
        "{} of {} points on the wall",
        on.len(),
        points.len()
    );
    let (xs, ys): (Vec<f64>, Vec<f64>) = on.iter().copied().unzip();
    let ((x0, x1), (y0, y1)) = (range(&xs), range(&ys));
    for (a, b) in [(x0, 1.25), (x1, 1.75), (y0, -0.25), (y1, 0.25)] {
        assert!((a - b).abs() < 0.02, "the wall's dashes reach {a}, not {b}");
    }
    eprintln!(
        "{} wall points on the grown box, the box's {} corners to {pixel:.4} m",
        on.len(),
        corners.len()
    );
}

/// `scooter_room`'s reference jumps three times (the room's wall takes the
/// cobot off its path and the follower takes it up again): the floor draws
/// the visited reference in four pieces (every polyline of its colour but the
/// legend's sample), none with a step longer than 2 cm (measured: 1.3 cm).
#[test]
fn the_visited_reference_is_broken_where_it_jumps() {
    let (csv, svg) = (tmp("plot_jumps.csv"), tmp("plot_jumps.svg"));
    run_to_csv("scooter_room", &csv);
    let (s, l) = plot_panel(&csv, &svg, "floor");
    let (_, bx, _) = axis(&l, true);
    let stroke = hex(cobot::figures::colour(0, true));
    let lines = polylines(&s);
    let pieces: Vec<_> = lines
        .iter()
        .filter(|(c, _)| *c == stroke)
        .map(|(_, p)| p)
        .collect();
    let legend = pieces.iter().filter(|p| p.len() == 2).count();
    assert_eq!(legend, 1, "one legend sample, and no piece of two points");
    let pieces: Vec<_> = pieces.into_iter().filter(|p| p.len() > 2).collect();
    let longest = pieces
        .iter()
        .flat_map(|p| p.windows(2))
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1) / bx.abs())
        .fold(0.0, f64::max);
    eprintln!("{} pieces, the longest step {longest:.4} m", pieces.len());
    assert_eq!(pieces.len(), 4);
    assert!(longest < 0.02, "a step of {longest} m");
}
