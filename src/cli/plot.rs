//! `cobot plot`, and `cobot run --plot`: a static figure from a run's or a
//! sweep's CSV.

use super::EXIT_BAD_INPUT;
use std::path::Path;
use std::process::ExitCode;

pub fn plot(csv: &Path, out: &Path, panel: Option<&str>, title: Option<&str>) -> ExitCode {
    match write_figure(csv, out, panel, title) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

/// Checks the figure's file name before anything runs.
pub(crate) fn check_figure_path(out: &Path) -> Result<(), String> {
    match out.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => Ok(()),
        _ => Err(format!(
            "{}: figures are SVG (name it FIG.svg); for a PNG convert the SVG (rsvg-convert, a browser)",
            out.display()
        )),
    }
}

/// Reads `csv`, draws its figure (or its one chart `panel`) and writes it to
/// `out`, whole or not at all.
pub(crate) fn write_figure(
    csv: &Path,
    out: &Path,
    panel: Option<&str>,
    title: Option<&str>,
) -> Result<(), String> {
    check_figure_path(out)?;
    let table = cobot::figures::Table::read(csv)?;
    let title = title.map(str::to_string).unwrap_or_else(|| {
        csv.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let svg = cobot::figures::figure(&table, &title, panel)
        .map_err(|e| format!("{}: {e}", csv.display()))?;
    let partial = out.with_extension("svg.partial");
    std::fs::write(&partial, svg)
        .and_then(|_| std::fs::rename(&partial, out))
        .map_err(|e| {
            let _ = std::fs::remove_file(&partial);
            format!("{}: cannot write the figure: {e}", out.display())
        })
}
