//! `cobot plot`, and `cobot run --plot`: a static figure (SVG or PNG) from a
//! run's or a sweep's CSV.

use super::EXIT_BAD_INPUT;
use std::path::Path;
use std::process::ExitCode;

pub fn plot(
    csvs: &[std::path::PathBuf],
    out: &Path,
    panel: Option<&str>,
    title: Option<&str>,
    world: Option<&str>,
    set: &[(String, String)],
) -> ExitCode {
    // The world the runs ran in, for the floor's obstacles, walls and guides.
    let scenery = match world {
        Some(w) => {
            let world = match super::load_checked(w, set) {
                Ok(w) => w,
                Err(code) => return code,
            };
            match world.build() {
                Ok(s) => s.scenery(),
                Err(e) => {
                    eprintln!("{e}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            }
        }
        None => cobot::figures::Scenery::default(),
    };
    match write_figure(csvs, out, panel, title, &scenery) {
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

/// Reads the CSVs, draws their figure (one run's or sweep's, or several runs'
/// over each other; or its one chart `panel`) and writes it to `out`, whole or
/// not at all.
pub(crate) fn write_figure(
    csvs: &[std::path::PathBuf],
    out: &Path,
    panel: Option<&str>,
    title: Option<&str>,
    scenery: &cobot::figures::Scenery,
) -> Result<(), String> {
    let format = check_figure_path(out)?;
    let stem = |p: &Path| {
        p.file_stem()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut runs = Vec::with_capacity(csvs.len());
    for csv in csvs {
        runs.push((
            stem(csv),
            cobot::figures::Table::read(csv).map_err(|e| e.to_string())?,
        ));
    }
    let title = title.map(str::to_string).unwrap_or_else(|| {
        csvs.iter()
            .filter_map(|c| c.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(", ")
    });
    let named = match csvs {
        [one] => one.display().to_string(),
        _ => "the runs".to_string(),
    };
    let bytes = cobot::figures::figure(&runs, &title, panel, format, scenery)
        .map_err(|e| format!("{named}: {e}"))?;
    // Whole or not at all: written beside it, renamed when complete.
    let fail = |e: std::io::Error| format!("{}: cannot write the figure: {e}", out.display());
    let (file, mut w) = cobot::sim::PartialFile::create(out).map_err(fail)?;
    std::io::Write::write_all(&mut w, &bytes)
        .and_then(|_| file.commit(w))
        .map_err(|e| {
            let _ = std::fs::remove_file(&file.partial);
            fail(e)
        })
}
