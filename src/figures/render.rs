//! Drawing charts with plotters: the panels' layout, axes, ticks and text, as
//! SVG or as PNG in an embedded font (the same bytes on every machine).

use super::charts::Chart;
use super::FigureError;
use plotters::prelude::*;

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

/// A range padded by 5 %, never empty: one value alone is padded by 5 % of
/// itself, and zero alone (a column that stayed at zero, a contact force never
/// met) spans -1 to 1, where 5 % of nothing would give an axis of 1e-10.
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
    } else if lo != 0.0 {
        0.05 * lo.abs()
    } else {
        1.0
    };
    (lo - pad, hi + pad)
}

/// Widens the narrower of two ranges so one unit is as long on both axes of a
/// `w` by `h` plot.
pub(super) fn equalise(x: (f64, f64), y: (f64, f64), w: f64, h: f64) -> ((f64, f64), (f64, f64)) {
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

fn register_font() -> Result<(), FigureError> {
    static REGISTERED: std::sync::OnceLock<Result<(), FigureError>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| FigureError::Font)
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
    unfold: bool,
) -> Result<(), FigureError>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| FigureError::Drawing {
        chart: None,
        error: e.to_string(),
    };
    root.fill(&WHITE).map_err(e)?;
    // A title fits the figure's width (about 0.55 em a character).
    let width = root.dim_in_pixel().0 as f64;
    let size = 22.0f64.min(width / (0.55 * title.chars().count().max(1) as f64));
    let root = root.titled(title, ("sans-serif", size)).map_err(e)?;
    let areas = root.split_evenly(grid);
    for (chart, area) in charts.iter().zip(areas.iter()) {
        draw(chart, area, unfold)?;
    }
    root.present().map_err(e)
}

/// The charts as one SVG, `columns` to a row, under `title`.
pub fn render(charts: &[Chart], title: &str, columns: usize) -> Result<String, FigureError> {
    register_font()?;
    let (rows, columns, size) = layout(charts.len(), columns);
    let mut out = String::new();
    draw_all(
        SVGBackend::with_string(&mut out, size).into_drawing_area(),
        charts,
        title,
        (rows, columns),
        false,
    )?;
    Ok(out)
}

/// The charts as one PNG (8-bit RGB), laid out as [`render`] does.
pub fn render_png(charts: &[Chart], title: &str, columns: usize) -> Result<Vec<u8>, FigureError> {
    register_font()?;
    let (rows, columns, (w, h)) = layout(charts.len(), columns);
    let mut pixels = vec![0u8; w as usize * h as usize * 3];
    draw_all(
        BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area(),
        charts,
        title,
        (rows, columns),
        true,
    )?;
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder
        .write_header()
        .and_then(|mut wr| wr.write_image_data(&pixels))
        .map_err(|e| FigureError::Png(e.to_string()))?;
    Ok(out)
}

/// A polyline cut where, on the screen, it turns by more than a right angle:
/// the bitmap backend joins a wide stroke's segments by mitres whose one side
/// has no limit, so a near reversal (a run pushed back along its track) would
/// draw a spike far past the turn, out of the frame. Each piece keeps the
/// turn's point.
fn unfolded(
    points: &[(f64, f64)],
    pixel: impl Fn(&(f64, f64)) -> (i32, i32),
) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    // The last two distinct pixels.
    let (mut a, mut b) = (None::<(i32, i32)>, None::<(i32, i32)>);
    for p in points {
        let q = pixel(p);
        if let (Some(a), Some(b)) = (a, b) {
            let along = i64::from(b.0 - a.0) * i64::from(q.0 - b.0)
                + i64::from(b.1 - a.1) * i64::from(q.1 - b.1);
            if q != b && along < 0 {
                let turn = runs.last().and_then(|r: &Vec<_>| r.last().copied());
                runs.push(turn.into_iter().collect());
            }
        }
        runs.last_mut().expect("one run at least").push(*p);
        if Some(q) != b {
            (a, b) = (b, Some(q));
        }
    }
    runs
}

/// The runs of a series' points between the points that are not numbers (a
/// series breaks its line there).
fn drawn_runs(points: &[(f64, f64)]) -> impl Iterator<Item = &[(f64, f64)]> {
    points
        .split(|p| !(p.0.is_finite() && p.1.is_finite()))
        .filter(|run| !run.is_empty())
}

/// The corner of the plotting area (pixel ranges `xs`, `ys`) where a legend
/// of `size` pixels covers the least of the lines (polylines in pixels,
/// sampled every 4 pixels along): the upper right unless another is clearer.
fn legend_corner(
    lines: &[Vec<(i32, i32)>],
    (xs, ys): (std::ops::Range<i32>, std::ops::Range<i32>),
    size: (i32, i32),
) -> SeriesLabelPosition {
    use SeriesLabelPosition::*;
    // The legend's box as plotters places it, 5 pixels in from the corner.
    let (w, h) = (size.0 + 5, size.1 + 5);
    let corners = [
        (UpperRight, xs.end - w..xs.end, ys.start..ys.start + h),
        (UpperLeft, xs.start..xs.start + w, ys.start..ys.start + h),
        (LowerRight, xs.end - w..xs.end, ys.end - h..ys.end),
        (LowerLeft, xs.start..xs.start + w, ys.end - h..ys.end),
    ];
    let mut covered = [0usize; 4];
    for line in lines {
        let mut sample = |x: f64, y: f64| {
            let (x, y) = (x.round() as i32, y.round() as i32);
            for (k, (_, cx, cy)) in corners.iter().enumerate() {
                if cx.contains(&x) && cy.contains(&y) {
                    covered[k] += 1;
                }
            }
        };
        if let [only] = line.as_slice() {
            sample(only.0 as f64, only.1 as f64);
        }
        for pair in line.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let (dx, dy) = (f64::from(b.0 - a.0), f64::from(b.1 - a.1));
            let n = (dx.hypot(dy) / 4.0).ceil().clamp(1.0, 1e4) as usize;
            for k in 0..n {
                let t = k as f64 / n as f64;
                sample(f64::from(a.0) + t * dx, f64::from(a.1) + t * dy);
            }
        }
    }
    let best = (0..4).min_by_key(|&k| covered[k]).unwrap_or(0);
    corners.into_iter().nth(best).map_or(UpperRight, |c| c.0)
}

fn draw<DB: DrawingBackend>(
    chart: &Chart,
    area: &DrawingArea<DB, plotters::coord::Shift>,
    unfold: bool,
) -> Result<(), FigureError>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| FigureError::Drawing {
        chart: Some(chart.name().to_string()),
        error: e.to_string(),
    };
    match chart {
        Chart::Plane {
            title,
            x_label,
            y_label,
            series,
            equal,
            marks,
            scenery,
            ..
        } => {
            // The view holds the runs and the obstacles; walls and guides
            // (a room, a long guide) are cut at its edge.
            let obstacles = scenery.obstacles.iter().flatten().map(|p| (p[0], p[1]));
            let all = || {
                series
                    .iter()
                    .flat_map(|s| s.points.iter().copied())
                    .chain(obstacles.clone())
            };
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
            let inside =
                |p: &[f64; 2]| p[0] >= xr.0 && p[0] <= xr.1 && p[1] >= yr.0 && p[1] <= yr.1;
            // Outlines cut into the runs of points inside the view.
            let runs = |outline: &[[f64; 2]]| -> Vec<Vec<(f64, f64)>> {
                let mut runs = vec![Vec::new()];
                for p in outline {
                    if inside(p) {
                        runs.last_mut().unwrap().push((p[0], p[1]));
                    } else if !runs.last().unwrap().is_empty() {
                        runs.push(Vec::new());
                    }
                }
                runs.retain(|r| r.len() > 1);
                runs
            };
            for o in &scenery.obstacles {
                let points: Vec<(f64, f64)> = o.iter().map(|p| (p[0], p[1])).collect();
                let (r, g, b) = OBSTACLE_FILL;
                c.draw_series(std::iter::once(Polygon::new(
                    points.clone(),
                    RGBColor(r, g, b).filled(),
                )))
                .map_err(e)?;
                c.draw_series(LineSeries::new(
                    points,
                    RGBColor(120, 120, 120).stroke_width(1),
                ))
                .map_err(e)?;
            }
            // The legend's entries, as they are labelled (for its size).
            let mut labels: Vec<&str> = Vec::new();
            for (outlines, (r, g, b), label) in [
                (&scenery.walls, WALL_STROKE, "virtual wall"),
                (&scenery.guides, GUIDE_STROKE, "guide"),
            ] {
                let style = RGBColor(r, g, b).stroke_width(1);
                let mut labelled = false;
                for run in outlines.iter().flat_map(|o| runs(o)) {
                    let drawn = c
                        .draw_series(DashedLineSeries::new(run, 6, 4, style))
                        .map_err(e)?;
                    if !labelled {
                        drawn.label(label).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], style)
                        });
                        labels.push(label);
                        labelled = true;
                    }
                }
            }
            let grey_first = series
                .first()
                .is_some_and(|s| s.name.starts_with("planned"));
            for (i, s) in series.iter().enumerate() {
                let (r, g, b) = colour(i, grey_first);
                let style = RGBColor(r, g, b).stroke_width(2);
                let pieces: Vec<Vec<(f64, f64)>> = drawn_runs(&s.points)
                    .flat_map(|run| {
                        if unfold {
                            unfolded(run, |p| c.backend_coord(p))
                        } else {
                            vec![run.to_vec()]
                        }
                    })
                    .collect();
                for (k, piece) in pieces.into_iter().enumerate() {
                    let drawn = c.draw_series(LineSeries::new(piece, style)).map_err(e)?;
                    if k == 0 {
                        drawn.label(s.name.as_str()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], style)
                        });
                        labels.push(s.name.as_str());
                    }
                }
                if *marks {
                    c.draw_series(
                        drawn_runs(&s.points)
                            .flatten()
                            .map(|p| Circle::new(*p, 3, RGBColor(r, g, b).filled())),
                    )
                    .map_err(e)?;
                }
            }
            // The legend in the corner the lines cross least; its size as
            // plotters lays it out (the sample and the text, 10 pixels of margin
            // about them), at about 7 pixels a character of the 12-pixel font.
            let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
            let legend = (50 + 7 * longest as i32, 20 + 16 * labels.len() as i32);
            let mut pixels: Vec<Vec<(i32, i32)>> = series
                .iter()
                .flat_map(|s| drawn_runs(&s.points))
                .map(|run| run.iter().map(|p| c.backend_coord(p)).collect())
                .collect();
            for o in scenery
                .obstacles
                .iter()
                .chain(&scenery.walls)
                .chain(&scenery.guides)
            {
                pixels.push(o.iter().map(|p| c.backend_coord(&(p[0], p[1]))).collect());
            }
            let (xs, ys) = c.plotting_area().get_pixel_range();
            c.configure_series_labels()
                .position(legend_corner(&pixels, (xs, ys), legend))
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

/// The floor's real obstacles, filled.
pub const OBSTACLE_FILL: (u8, u8, u8) = (200, 200, 200);
/// The floor's virtual walls, dashed.
pub const WALL_STROKE: (u8, u8, u8) = (170, 40, 40);
/// The floor's guides, dashed.
pub const GUIDE_STROKE: (u8, u8, u8) = (40, 130, 60);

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::charts::{Scenery, Series};

    /// The columns (least, most) of the pixels of colour `c` in rows
    /// `rows` of a PNG.
    fn columns_of(png: &[u8], c: (u8, u8, u8), rows: std::ops::Range<u32>) -> (u32, u32) {
        let mut reader = png::Decoder::new(std::io::Cursor::new(png))
            .read_info()
            .unwrap();
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut pixels).unwrap();
        let mut span = (u32::MAX, 0);
        for y in rows {
            for x in 0..info.width {
                let i = 3 * (y * info.width + x) as usize;
                if (pixels[i], pixels[i + 1], pixels[i + 2]) == c {
                    span = (span.0.min(x), span.1.max(x));
                }
            }
        }
        span
    }

    /// The legend goes to the corner the lines cross least: the upper right
    /// when it is clear or no corner is clearer, else the clearest.
    #[test]
    fn the_legend_takes_the_clearest_corner() {
        use SeriesLabelPosition::*;
        let plot = (0..400, 0..300);
        let size = (100, 50);
        let at = |lines: &[Vec<(i32, i32)>]| legend_corner(lines, plot.clone(), size);
        assert!(matches!(at(&[]), UpperRight));
        // A line rising to the upper right corner, along the top.
        let rising = vec![(0, 299), (300, 20), (399, 10)];
        assert!(matches!(at(&[rising]), UpperLeft | LowerRight));
        // Along the top and the bottom, and up the right side: the lower left is clear.
        let around = vec![(0, 5), (399, 5), (399, 295), (150, 295)];
        assert!(matches!(at(&[around]), LowerLeft));
        // Every corner crossed the same (a box round the edge): the upper right.
        let frame = vec![(0, 2), (399, 2), (399, 297), (0, 297), (0, 2)];
        assert!(matches!(at(&[frame]), UpperRight));
        // A line segment crossing a corner without a point inside it counts.
        let diagonal = vec![(250, -10), (410, 60)];
        assert!(!matches!(at(&[diagonal]), UpperRight));
    }

    /// A track pushed out and back along itself (a pixel or two apart on
    /// the way back) ends in the PNG where its points do, as the same track
    /// drawn one way does: no mitre spike past the turn.
    #[test]
    fn a_png_track_that_turns_back_ends_where_its_points_do() {
        let png = |points: Vec<(f64, f64)>| {
            let frame = vec![(0.0, -1.0), (1.0, 1.0)];
            let chart = Chart::Plane {
                name: "floor".into(),
                title: "a turn".into(),
                x_label: "x".into(),
                y_label: "y".into(),
                series: vec![
                    Series {
                        name: "track".into(),
                        points,
                    },
                    Series {
                        name: "frame".into(),
                        points: frame,
                    },
                ],
                equal: false,
                marks: false,
                scenery: Scenery::default(),
            };
            render_png(&[chart], "t", 1).unwrap()
        };
        // Below the legend, above the x labels.
        let rows = 160..400;
        let track = colour(0, false);
        let one_way = columns_of(&png(vec![(0.0, 0.0), (1.0, 0.0)]), track, rows.clone());
        // About 165 pixels a unit up the chart: back 0.5 to 2 pixels off.
        for back in [
            0.003, 0.005, 0.007, 0.009, 0.012, -0.003, -0.005, -0.007, -0.009, -0.012,
        ] {
            let points = vec![(0.0, 0.0), (1.0, 0.0), (0.0, back)];
            let drawn = columns_of(&png(points), track, rows.clone());
            eprintln!("one way {one_way:?}, out and back {drawn:?} ({back})");
            assert!(
                drawn.1 <= one_way.1 + 2 && drawn.0 + 2 >= one_way.0,
                "the track drawn out and back spans columns {drawn:?}, one way {one_way:?}"
            );
        }
    }
}
