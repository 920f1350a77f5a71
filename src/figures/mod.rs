//! Static figures (SVG or PNG, with plotters) from a run's or a sweep's CSV:
//! beside the recording, for papers and reports.
//!
//! A run gives the traced path over the planned one in the floor plane (the
//! paper's Figs. 8 and 9 on the jib), `|dR|` and the error components against the
//! pathlength (Fig. 10 on Scooter), the steering angles and rates, the slip on
//! the physics plant, and the task path in `(x, y, theta)` (Fig. 11). A sweep
//! gives each metric against the first varied value.
//!
//! Three rooms: [`table`] reads a CSV into columns, [`charts`] chooses what to
//! draw from them, [`render`] draws charts to SVG or PNG; [`FigureError`] says
//! why a figure cannot be drawn.

mod charts;
mod error;
mod render;
mod table;

pub use error::FigureError;

pub use charts::{
    charts, kept, overlay, run_charts, sweep_charts, Chart, Scenery, Series, MAX_POINTS,
};
pub use render::{
    colour, padded, render, render_png, tick, Format, GUIDE_STROKE, OBSTACLE_FILL, PANEL,
    WALL_STROKE,
};
pub use table::Table;

/// The figure of one CSV (a run's or a sweep's) or of several runs' over each
/// other, or of its one chart `panel`, as the file's bytes; the floor chart
/// draws `scenery` under the runs.
pub fn figure(
    runs: &[(String, Table)],
    title: &str,
    panel: Option<&str>,
    format: Format,
    scenery: &Scenery,
) -> Result<Vec<u8>, FigureError> {
    let mut charts = match runs {
        [(_, t)] => charts(t, panel)?,
        _ => overlay(runs, panel)?,
    };
    for chart in &mut charts {
        if let Chart::Plane {
            name, scenery: s, ..
        } = chart
        {
            if name == "floor" {
                *s = scenery.clone();
            }
        }
    }
    let columns = if charts.len() > 4 { 3 } else { 2 };
    match format {
        Format::Svg => render(&charts, title, columns).map(String::into_bytes),
        Format::Png => render_png(&charts, title, columns),
    }
}

#[cfg(test)]
mod tests {
    use super::render::equalise;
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

    /// The visited reference breaks where it moved more than ten times as far
    /// as the cobot between two rows, and more than 1 mm; not where it moved
    /// with the cobot, nor by less than 1 mm with the cobot at rest.
    #[test]
    fn the_visited_reference_breaks_where_it_jumps() {
        let table = |rows: &[[f64; 4]]| {
            let mut text = String::from("t,s,x,y,ref_x,ref_y,err_norm,err_x,err_y\n");
            for (i, r) in rows.iter().enumerate() {
                text += &format!("{i},0,{},{},{},{},0,0,0\n", r[0], r[1], r[2], r[3]);
            }
            Table::parse("t.csv", &text).unwrap()
        };
        let floor = |t: &Table| match &run_charts(t).unwrap()[0] {
            Chart::Plane { series, .. } => series[0].points.clone(),
            _ => unreachable!(),
        };
        let breaks = |p: &[(f64, f64)]| p.iter().filter(|q| q.0.is_nan()).count();
        // Following: the reference moves with the cobot.
        let along = table(&[
            [0.0, 0.0, 0.0, 0.0],
            [0.1, 0.0, 0.1, 0.0],
            [0.2, 0.0, 0.2, 0.0],
        ]);
        assert_eq!(breaks(&floor(&along)), 0);
        // At rest, the reference creeps by half a millimetre: no break.
        let creep = table(&[[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0005, 0.0]]);
        assert_eq!(breaks(&floor(&creep)), 0);
        // Two jumps, of 0.5 m with the cobot 1 cm on, then back.
        let jumps = table(&[
            [0.0, 0.0, 0.0, 0.0],
            [0.01, 0.0, 0.01, 0.5],
            [0.02, 0.0, 0.02, 0.5],
            [0.03, 0.0, 0.03, 0.0],
        ]);
        let p = floor(&jumps);
        assert_eq!(breaks(&p), 2);
        assert_eq!(p.len(), 6);
        assert!(p[1].0.is_nan() && p[4].0.is_nan());
    }

    /// One value alone gets an axis about it, zero alone -1 to 1 (not the
    /// 1e-10 that 5 % of nothing gives).
    #[test]
    fn a_constant_series_gets_a_readable_range() {
        assert_eq!(padded([0.0, 0.0].into_iter()), (-1.0, 1.0));
        assert_eq!(padded([5.0].into_iter()), (4.75, 5.25));
        assert_eq!(padded([-2.0, -2.0].into_iter()), (-2.1, -1.9));
        assert_eq!(padded([0.0, 2.0].into_iter()), (-0.1, 2.1));
        assert_eq!(padded([f64::NAN].into_iter()), (-1.0, 1.0));
    }

    #[test]
    fn a_bad_csv_names_its_line() {
        let e = Table::parse("f.csv", "t,x\n0,1\n1,zz\n").unwrap_err();
        assert_eq!(e.to_string(), "f.csv:3: `zz` under `x` is not a number");
        assert_eq!(
            e,
            FigureError::NotANumber {
                file: "f.csv".into(),
                line: 3,
                text: "zz".into(),
                column: "x".into()
            }
        );
        let e = Table::parse("f.csv", "t,x\n0,1,2\n").unwrap_err();
        assert_eq!(e.to_string(), "f.csv:2: 3 cells, the header has 2");
        assert_eq!(
            Table::parse("f.csv", "").unwrap_err(),
            FigureError::NoHeader {
                file: "f.csv".into()
            }
        );
        assert_eq!(
            Table::parse("f.csv", "t,x\n").unwrap_err().to_string(),
            "f.csv: no rows"
        );
        let t = Table::parse(
            "s.csv",
            "sweep,cases,case,a,status,x,failure\nab,2,0,1,ok,2,\nab,2,1,2,failed,,plant\n",
        )
        .unwrap();
        assert_eq!(t.sweep, Some(vec!["a".to_string()]));
        assert!(t.column("x").unwrap()[1].is_nan());
    }
}
