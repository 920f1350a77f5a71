//! `cobot plot`, and `cobot run --plot`: a static figure (SVG or PNG) from a
//! run's or a sweep's CSV.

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

/// The figure's format, from its file name, checked before anything runs.
pub(crate) fn check_figure_path(out: &Path) -> Result<cobot::figures::Format, String> {
    cobot::figures::Format::of(out)
        .ok_or_else(|| format!("{}: a figure is FIG.svg or FIG.png", out.display()))
}

/// Reads `csv`, draws its figure (or its one chart `panel`) and writes it to
/// `out`, whole or not at all.
pub(crate) fn write_figure(
    csv: &Path,
    out: &Path,
    panel: Option<&str>,
    title: Option<&str>,
) -> Result<(), String> {
    let format = check_figure_path(out)?;
    let table = cobot::figures::Table::read(csv)?;
    let title = title.map(str::to_string).unwrap_or_else(|| {
        csv.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let bytes = cobot::figures::figure(&table, &title, panel, format)
        .map_err(|e| format!("{}: {e}", csv.display()))?;
    let partial = out.with_file_name(format!(
        "{}.partial",
        out.file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default()
    ));
    std::fs::write(&partial, bytes)
        .and_then(|_| std::fs::rename(&partial, out))
        .map_err(|e| {
            let _ = std::fs::remove_file(&partial);
            format!("{}: cannot write the figure: {e}", out.display())
        })
}
