//! Static figures (SVG or PNG, with plotters) from a run's or a sweep's CSV:
//! beside the recording, for papers and reports.
//!
//! A run gives the traced path over the planned one in the floor plane (the
//! paper's Figs. 8 and 9 on the jib), `|dR|` and the error components against the
//! pathlength (Fig. 10 on Scooter), the steering angles and rates, the slip on
//! the physics plant, and the task path in `(x, y, theta)` (Fig. 11). A sweep
//! gives each metric against the first varied value.

use plotters::prelude::*;
use std::path::Path;

/// A CSV read as columns of numbers (empty and text cells are NaN).
#[derive(Clone, Debug)]
pub struct Table {
    pub header: Vec<String>,
    pub columns: Vec<Vec<f64>>,
    /// A sweep's CSV (its first line `# cobot sweep ...`), with its varied keys.
    pub sweep: Option<Vec<String>>,
}

/// Text columns of a sweep's CSV.
const TEXT_COLUMNS: [&str; 2] = ["status", "failure"];

impl Table {
    /// Reads `path`; errors name the file and line.
    pub fn read(path: &Path) -> Result<Table, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        Table::parse(&path.display().to_string(), &text)
    }

    pub fn parse(name: &str, text: &str) -> Result<Table, String> {
        let mut lines = text.lines().enumerate();
        let mut sweep = false;
        let header = loop {
            match lines.next() {
                Some((_, l)) if l.starts_with('#') => sweep |= l.starts_with("# cobot sweep"),
                Some((_, l)) if l.trim().is_empty() => {}
                Some((_, l)) => {
                    break l
                        .split(',')
                        .map(|s| s.trim().to_string())
                        .collect::<Vec<_>>()
                }
                None => return Err(format!("{name}: no header line (is it a cobot CSV?)")),
            }
        };
        let text_column: Vec<bool> = header
            .iter()
            .map(|h| TEXT_COLUMNS.contains(&h.as_str()))
            .collect();
        let mut columns = vec![Vec::new(); header.len()];
        for (n, line) in lines {
            if line.trim().is_empty() || line.starts_with('#') {
                continue;
            }
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != header.len() {
                return Err(format!(
                    "{name}:{}: {} cells, the header has {}",
                    n + 1,
                    cells.len(),
                    header.len()
                ));
            }
            for (i, c) in cells.iter().enumerate() {
                let c = c.trim();
                let v = if c.is_empty() || text_column[i] {
                    f64::NAN
                } else {
                    c.parse::<f64>().map_err(|_| {
                        format!(
                            "{name}:{}: `{c}` under `{}` is not a number",
                            n + 1,
                            header[i]
                        )
                    })?
                };
                columns[i].push(v);
            }
        }
        if columns.first().is_none_or(|c| c.is_empty()) {
            return Err(format!("{name}: no rows"));
        }
        // A sweep's varied keys sit between `case` and `status`.
        let sweep = sweep.then(|| {
            let end = header.iter().position(|h| h == "status").unwrap_or(1);
            header[1.min(end)..end].to_vec()
        });
        Ok(Table {
            header,
            columns,
            sweep,
        })
    }

    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.header
            .iter()
            .position(|h| h == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// The columns `prefix0`, `prefix1`, ... that exist.
    fn numbered(&self, prefix: &str) -> Vec<(String, &[f64])> {
        (0..)
            .map_while(|i| {
                let n = format!("{prefix}{i}");
                self.column(&n).map(|c| (n, c))
            })
            .collect()
    }
}

/// One line of a plot, in data coordinates.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// One plot of a figure.
#[derive(Clone, Debug)]
pub enum Chart {
    Plane {
        /// Its name for `--panel`.
        name: String,
        title: String,
        x_label: String,
        y_label: String,
        series: Vec<Series>,
        /// Metres on both axes: one scale, so a circle is round.
        equal: bool,
        /// A mark at each point (a sweep's cases).
        marks: bool,
    },
    /// A path in three task coordinates.
    Space {
        name: String,
        title: String,
        labels: [String; 3],
        points: Vec<(f64, f64, f64)>,
    },
}

impl Chart {
    pub fn name(&self) -> &str {
        match self {
            Chart::Plane { name, .. } | Chart::Space { name, .. } => name,
        }
    }
}

/// The most points a series draws: beyond, every k-th (and the last).
pub const MAX_POINTS: usize = 4000;

/// The indices a series of `n` points draws.
pub fn kept(n: usize) -> impl Iterator<Item = usize> {
    let k = n.div_ceil(MAX_POINTS).max(1);
    (0..n)
        .step_by(k)
        .chain((n > 0 && !(n - 1).is_multiple_of(k)).then_some(n - 1))
}

fn series(name: &str, x: &[f64], y: &[f64]) -> Series {
    Series {
        name: name.to_string(),
        points: kept(x.len())
            .map(|i| (x[i], y[i]))
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .collect(),
    }
}

/// The charts of a run's CSV.
pub fn run_charts(t: &Table) -> Result<Vec<Chart>, String> {
    let need = |n: &str| {
        t.column(n)
            .ok_or_else(|| format!("no `{n}` column: not a cobot run CSV"))
    };
    let (time, s, x, y) = (need("t")?, need("s")?, need("x")?, need("y")?);
    let (rx, ry) = (need("ref_x")?, need("ref_y")?);
    let theta = t.column("theta");
    let mut charts = vec![Chart::Plane {
        name: "floor".into(),
        title: "The traced path over the planned one (Figs. 8, 9)".into(),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        series: vec![series("planned (visited)", rx, ry), series("traced", x, y)],
        equal: true,
        marks: false,
    }];
    charts.push(Chart::Plane {
        name: "error".into(),
        title: "|dR| against the pathlength".into(),
        x_label: "s".into(),
        y_label: "|dR|".into(),
        series: vec![series("|dR|", s, need("err_norm")?)],
        equal: false,
        marks: false,
    });
    let mut components = vec![
        series("dx", s, need("err_x")?),
        series("dy", s, need("err_y")?),
    ];
    // A SCARA arm's height, and a heading where the task has one.
    for (label, column) in [("dz", "err_z"), ("dtheta", "err_theta")] {
        if let Some(c) = t.column(column) {
            components.push(series(label, s, c));
        }
    }
    charts.push(Chart::Plane {
        name: "components".into(),
        title: "Error components against the pathlength (Fig. 10)".into(),
        x_label: "s".into(),
        y_label: "dR".into(),
        series: components,
        equal: false,
        marks: false,
    });
    // A person who reacts: where the hand meant to go against where it went.
    if let (Some(hx), Some(hy), Some(ix), Some(iy)) = (
        t.column("hand_x"),
        t.column("hand_y"),
        t.column("intent_x"),
        t.column("intent_y"),
    ) {
        charts.push(Chart::Plane {
            name: "person".into(),
            title: "The person's intended path and the handle's".into(),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: vec![series("intent", ix, iy), series("handle", hx, hy)],
            equal: true,
            marks: false,
        });
    }
    for (name, prefix, title, unit) in [
        ("steering", "phi_", "Steering angles", "rad"),
        ("rates", "phi_rate_", "Steering rates, commanded", "rad/s"),
        ("slip", "slip_", "Lateral slip (physics plant)", "m/s"),
    ] {
        let columns = t.numbered(prefix);
        if columns.is_empty() {
            continue;
        }
        charts.push(Chart::Plane {
            name: name.into(),
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: unit.into(),
            series: columns.iter().map(|(n, c)| series(n, time, c)).collect(),
            equal: false,
            marks: false,
        });
    }
    // The task path in three coordinates, where the heading turns at all.
    let turns = theta.is_some_and(|th| {
        let (lo, hi) = padded(th.iter().copied());
        hi - lo > 1e-3
    });
    if let (Some(th), true) = (theta, turns) {
        charts.push(Chart::Space {
            name: "task".into(),
            title: "The task path in (x, y, theta) (Fig. 11)".into(),
            labels: ["x [m]".into(), "y [m]".into(), "theta [rad]".into()],
            points: kept(x.len())
                .map(|i| (x[i], y[i], th[i]))
                .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite())
                .collect(),
        });
    }
    Ok(charts)
}

/// The charts of a sweep's CSV: each metric that varies against the first varied
/// value, one line per combination of the other varied values (sorted by the
/// first), a mark at each case.
pub fn sweep_charts(t: &Table) -> Result<Vec<Chart>, String> {
    let keys = t.sweep.clone().unwrap_or_default();
    let key = keys
        .first()
        .ok_or_else(|| "the sweep CSV names no varied key".to_string())?;
    let x = t.column(key).ok_or_else(|| format!("no `{key}` column"))?;
    let others: Vec<(&String, &[f64])> = keys[1..]
        .iter()
        .filter_map(|k| t.column(k).map(|c| (k, c)))
        .collect();
    // The cases of each combination of the other values, in first-seen order.
    let mut groups: Vec<(Vec<u64>, Vec<usize>)> = Vec::new();
    for i in 0..x.len() {
        let id: Vec<u64> = others.iter().map(|(_, c)| c[i].to_bits()).collect();
        match groups.iter_mut().find(|g| g.0 == id) {
            Some(g) => g.1.push(i),
            None => groups.push((id, vec![i])),
        }
    }
    for g in &mut groups {
        g.1.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    }
    let start = t.header.iter().position(|h| h == "status").unwrap_or(0) + 1;
    let mut charts = Vec::new();
    for name in &t.header[start..] {
        let y = t.column(name).unwrap_or(&[]);
        let finite: Vec<f64> = y.iter().copied().filter(|v| v.is_finite()).collect();
        // A metric the sweep did not change says nothing against the value.
        if TEXT_COLUMNS.contains(&name.as_str())
            || finite.is_empty()
            || finite.iter().all(|v| *v == finite[0])
        {
            continue;
        }
        let series = groups
            .iter()
            .map(|(_, cases)| {
                let label = others
                    .iter()
                    .map(|(k, c)| format!("{k} = {}", tick(c[cases[0]])))
                    .collect::<Vec<_>>()
                    .join(", ");
                Series {
                    name: if label.is_empty() {
                        name.clone()
                    } else {
                        label
                    },
                    points: cases
                        .iter()
                        .map(|&i| (x[i], y[i]))
                        .filter(|(a, b)| a.is_finite() && b.is_finite())
                        .collect(),
                }
            })
            .collect();
        charts.push(Chart::Plane {
            name: name.clone(),
            title: format!("{name} against {key}"),
            x_label: key.clone(),
            y_label: name.to_string(),
            series,
            equal: false,
            marks: true,
        });
    }
    if charts.is_empty() {
        return Err("no metric changes across the sweep's cases".into());
    }
    Ok(charts)
}

/// Ten distinct colours (Tableau 10), the recording's; a planned path is grey.
const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// The colour of series `i` of a chart whose first series `grey_first` is a
/// planned path.
pub fn colour(i: usize, grey_first: bool) -> (u8, u8, u8) {
    match (grey_first, i) {
        (true, 0) => (150, 150, 150),
        (true, i) => PALETTE[(i - 1) % PALETTE.len()],
        (false, i) => PALETTE[i % PALETTE.len()],
    }
}

/// A range padded by 5 %, never empty.
pub fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        0.05 * lo.abs().max(1e-9)
    };
    (lo - pad, hi + pad)
}

/// Widens the narrower of two ranges so one unit is as long on both axes of a
/// `w` by `h` plot.
fn equalise(x: (f64, f64), y: (f64, f64), w: f64, h: f64) -> ((f64, f64), (f64, f64)) {
    let (sx, sy) = ((x.1 - x.0) / w, (y.1 - y.0) / h);
    if sx > sy {
        let grow = (sx * h - (y.1 - y.0)) / 2.0;
        (x, (y.0 - grow, y.1 + grow))
    } else {
        let grow = (sy * w - (x.1 - x.0)) / 2.0;
        ((x.0 - grow, x.1 + grow), y)
    }
}

/// Size of one chart, pixels: its caption's height, margin and label areas.
pub const PANEL: (u32, u32) = (560, 420);
const CAPTION: u32 = 30;
const MARGIN: u32 = 10;
const X_LABELS: u32 = 40;
const Y_LABELS: u32 = 60;

/// The figure's file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Svg,
    Png,
}

impl Format {
    /// By the file's extension (`.svg`, `.png`, any case).
    pub fn of(path: &std::path::Path) -> Option<Format> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "svg" => Some(Format::Svg),
            "png" => Some(Format::Png),
            _ => None,
        }
    }
}

/// DejaVu Sans (its licence beside it): the text of every figure, so that the
/// layout is the same on every machine and a PNG needs no system fonts.
const FONT: &[u8] = include_bytes!("DejaVuSans.ttf");

fn register_font() -> Result<(), String> {
    static REGISTERED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| "the embedded font does not load".to_string())
        })
        .clone()
}

/// The grid of a figure of `n` charts, `columns` to a row, and its size (pixels).
fn layout(n: usize, columns: usize) -> (usize, usize, (u32, u32)) {
    let columns = columns.clamp(1, n.max(1));
    let rows = n.div_ceil(columns).max(1);
    (
        rows,
        columns,
        (PANEL.0 * columns as u32, PANEL.1 * rows as u32 + 40),
    )
}

fn draw_all<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    charts: &[Chart],
    title: &str,
    grid: (usize, usize),
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e}");
    root.fill(&WHITE).map_err(e)?;
    // A title fits the figure's width (about 0.55 em a character).
    let width = root.dim_in_pixel().0 as f64;
    let size = 22.0f64.min(width / (0.55 * title.chars().count().max(1) as f64));
    let root = root.titled(title, ("sans-serif", size)).map_err(e)?;
    let areas = root.split_evenly(grid);
    for (chart, area) in charts.iter().zip(areas.iter()) {
        draw(chart, area).map_err(|m| format!("drawing {}: {m}", chart.name()))?;
    }
    root.present().map_err(e)
}

/// The charts as one SVG, `columns` to a row, under `title`.
pub fn render(charts: &[Chart], title: &str, columns: usize) -> Result<String, String> {
    register_font()?;
    let (rows, columns, size) = layout(charts.len(), columns);
    let mut out = String::new();
    draw_all(
        SVGBackend::with_string(&mut out, size).into_drawing_area(),
        charts,
        title,
        (rows, columns),
    )?;
    Ok(out)
}

/// The charts as one PNG (8-bit RGB), laid out as [`render`] does.
pub fn render_png(charts: &[Chart], title: &str, columns: usize) -> Result<Vec<u8>, String> {
    register_font()?;
    let (rows, columns, (w, h)) = layout(charts.len(), columns);
    let mut pixels = vec![0u8; w as usize * h as usize * 3];
    draw_all(
        BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area(),
        charts,
        title,
        (rows, columns),
    )?;
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder
        .write_header()
        .and_then(|mut wr| wr.write_image_data(&pixels))
        .map_err(|e| format!("encoding the PNG: {e}"))?;
    Ok(out)
}

fn draw<DB: DrawingBackend>(
    chart: &Chart,
    area: &DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    match chart {
        Chart::Plane {
            title,
            x_label,
            y_label,
            series,
            equal,
            marks,
            ..
        } => {
            let all = || series.iter().flat_map(|s| s.points.iter());
            let mut xr = padded(all().map(|p| p.0));
            let mut yr = padded(all().map(|p| p.1));
            // The caption drawn apart, so that the plotting area is exactly the
            // rest less the margins and the label areas.
            let (top, body) = area.split_vertically(CAPTION);
            let (w, _) = top.dim_in_pixel();
            top.draw(&Text::new(
                title.as_str(),
                (w as i32 / 2, 8),
                ("sans-serif", 16).into_font().color(&BLACK).pos(
                    plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Top,
                    ),
                ),
            ))
            .map_err(e)?;
            if *equal {
                let (bw, bh) = body.dim_in_pixel();
                let w = bw as f64 - 2.0 * MARGIN as f64 - Y_LABELS as f64;
                let h = bh as f64 - 2.0 * MARGIN as f64 - X_LABELS as f64;
                (xr, yr) = equalise(xr, yr, w, h);
            }
            let mut c = ChartBuilder::on(&body)
                .margin(MARGIN)
                .x_label_area_size(X_LABELS)
                .y_label_area_size(Y_LABELS)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
                .map_err(e)?;
            c.configure_mesh()
                .x_desc(x_label.as_str())
                .y_desc(y_label.as_str())
                .light_line_style(RGBColor(235, 235, 235))
                .x_label_formatter(&|v| tick_on(*v, xr.1 - xr.0))
                .y_label_formatter(&|v| tick_on(*v, yr.1 - yr.0))
                .draw()
                .map_err(e)?;
            let grey_first = series
                .first()
                .is_some_and(|s| s.name.starts_with("planned"));
            for (i, s) in series.iter().enumerate() {
                let (r, g, b) = colour(i, grey_first);
                let style = RGBColor(r, g, b).stroke_width(2);
                c.draw_series(LineSeries::new(s.points.iter().copied(), style))
                    .map_err(e)?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                if *marks {
                    c.draw_series(
                        s.points
                            .iter()
                            .map(|p| Circle::new(*p, 3, RGBColor(r, g, b).filled())),
                    )
                    .map_err(e)?;
                }
            }
            c.configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .draw()
                .map_err(e)?;
        }
        Chart::Space {
            title,
            labels,
            points,
            ..
        } => {
            let r = |k: usize| {
                padded(points.iter().map(|p| match k {
                    0 => p.0,
                    1 => p.1,
                    _ => p.2,
                }))
            };
            let (xr, yr, zr) = (r(0), r(1), r(2));
            // plotters' 3D axes: x across, y up, z into the page; theta goes up.
            let mut c = ChartBuilder::on(area)
                .margin(10)
                .caption(title, ("sans-serif", 16))
                .build_cartesian_3d(xr.0..xr.1, zr.0..zr.1, yr.0..yr.1)
                .map_err(e)?;
            c.with_projection(|mut p| {
                p.yaw = 0.6;
                p.pitch = 0.35;
                p.scale = 0.8;
                p.into_matrix()
            });
            c.configure_axes()
                .light_grid_style(BLACK.mix(0.1))
                .max_light_lines(3)
                .x_formatter(&|v| tick_on(*v, xr.1 - xr.0))
                .y_formatter(&|v| tick_on(*v, zr.1 - zr.0))
                .z_formatter(&|v| tick_on(*v, yr.1 - yr.0))
                .draw()
                .map_err(e)?;
            let (r, g, b) = colour(0, false);
            c.draw_series(LineSeries::new(
                points.iter().map(|p| (p.0, p.2, p.1)),
                RGBColor(r, g, b).stroke_width(2),
            ))
            .map_err(e)?
            .label(format!("({}, {}, {})", labels[0], labels[1], labels[2]))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(r, g, b)));
            c.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .draw()
                .map_err(e)?;
        }
    }
    Ok(())
}

/// A tick label on an axis spanning `span`: a rounding's residue of zero is zero.
fn tick_on(v: f64, span: f64) -> String {
    if v.abs() < 1e-9 * span {
        "0".into()
    } else {
        tick(v)
    }
}

/// A number as a label: plain, with an exponent when very small or large.
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.to_string()
        }
    }
}

/// The charts of a CSV (a run's or a sweep's), or its one chart `panel`.
pub fn charts(t: &Table, panel: Option<&str>) -> Result<Vec<Chart>, String> {
    let mut charts = if t.sweep.is_some() {
        sweep_charts(t)?
    } else {
        run_charts(t)?
    };
    if let Some(p) = panel {
        let names: Vec<String> = charts.iter().map(|c| c.name().to_string()).collect();
        charts.retain(|c| c.name() == p);
        if charts.is_empty() {
            return Err(format!(
                "no chart `{p}` in this figure (it has: {})",
                names.join(", ")
            ));
        }
    }
    Ok(charts)
}

/// The charts of several runs' CSVs over each other: each chart of the first run,
/// with the same chart of every other run added to it, its series named by the
/// run (`label: series`). A chart one of them lacks is drawn from those that
/// have it.
pub fn overlay(runs: &[(String, Table)], panel: Option<&str>) -> Result<Vec<Chart>, String> {
    let mut merged: Vec<Chart> = Vec::new();
    for (label, t) in runs {
        if t.sweep.is_some() {
            return Err(format!("{label}: a sweep's CSV is drawn alone"));
        }
        for chart in charts(t, panel).map_err(|e| format!("{label}: {e}"))? {
            let Chart::Plane { name, series, .. } = &chart else {
                // The task path in (x, y, theta): the first run's.
                if !merged.iter().any(|c| c.name() == chart.name()) {
                    merged.push(chart);
                }
                continue;
            };
            let named: Vec<Series> = series
                .iter()
                .map(|s| Series {
                    name: format!("{label}: {}", s.name),
                    points: s.points.clone(),
                })
                .collect();
            match merged.iter_mut().find(|c| c.name() == name) {
                Some(Chart::Plane { series: all, .. }) => {
                    for (s, mut n) in series.iter().zip(named) {
                        // A series every run shares (the same intent, the same
                        // planned path) is drawn once, under its own name.
                        match all.iter_mut().find(|a| a.points == n.points) {
                            Some(a) => a.name = s.name.clone(),
                            None => {
                                n.points.shrink_to_fit();
                                all.push(n);
                            }
                        }
                    }
                }
                _ => {
                    let mut chart = chart.clone();
                    if let Chart::Plane { series, .. } = &mut chart {
                        *series = named;
                    }
                    merged.push(chart);
                }
            }
        }
    }
    Ok(merged)
}

/// The figure of one CSV (a run's or a sweep's) or of several runs' over each
/// other, or of its one chart `panel`, as the file's bytes.
pub fn figure(
    runs: &[(String, Table)],
    title: &str,
    panel: Option<&str>,
    format: Format,
) -> Result<Vec<u8>, String> {
    let charts = match runs {
        [(_, t)] => charts(t, panel)?,
        _ => overlay(runs, panel)?,
    };
    let columns = if charts.len() > 4 { 3 } else { 2 };
    match format {
        Format::Svg => render(&charts, title, columns).map(String::into_bytes),
        Format::Png => render_png(&charts, title, columns),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_series_keeps_every_kth_point_and_the_last() {
        assert_eq!(kept(5).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4]);
        let k: Vec<usize> = kept(10_001).collect();
        // k = 3: 0, 3, ..., 9999, then the last.
        assert_eq!(k.len(), 3335);
        assert_eq!((k[1], *k.last().unwrap()), (3, 10_000));
        assert!(kept(8001).count() <= MAX_POINTS + 1);
    }

    #[test]
    fn equal_axes_have_one_scale() {
        let ((x0, x1), (y0, y1)) = equalise((0.0, 4.0), (0.0, 1.0), 400.0, 300.0);
        assert!(((x1 - x0) / 400.0 - (y1 - y0) / 300.0).abs() < 1e-15);
        assert_eq!((x0, x1), (0.0, 4.0));
        assert!(y0 < 0.0 && y1 > 1.0);
    }

    #[test]
    fn a_bad_csv_names_its_line() {
        let e = Table::parse("f.csv", "t,x\n0,1\n1,zz\n").unwrap_err();
        assert_eq!(e, "f.csv:3: `zz` under `x` is not a number");
        let e = Table::parse("f.csv", "t,x\n0,1,2\n").unwrap_err();
        assert_eq!(e, "f.csv:2: 3 cells, the header has 2");
        assert!(Table::parse("f.csv", "").unwrap_err().contains("no header"));
        let t = Table::parse(
            "s.csv",
            "# cobot sweep ab: 2 cases\ncase,a,status,x,failure\n0,1,ok,2,\n1,2,failed,,plant\n",
        )
        .unwrap();
        assert_eq!(t.sweep, Some(vec!["a".to_string()]));
        assert!(t.column("x").unwrap()[1].is_nan());
    }
}
