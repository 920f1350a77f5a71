//! Why a figure cannot be drawn, each case with what it names (file, line,
//! column, chart).

/// Why a figure cannot be drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum FigureError {
    /// The CSV `file` cannot be read.
    Read { file: String, error: String },
    /// The CSV `file` has no header line.
    NoHeader { file: String },
    /// Line `line` of `file` has `cells` cells where its header has `header`.
    Width {
        file: String,
        line: usize,
        cells: usize,
        header: usize,
    },
    /// Line `line` of `file` holds `text` under `column`, which is not a number.
    NotANumber {
        file: String,
        line: usize,
        text: String,
        column: String,
    },
    /// The CSV `file` has a header and no rows.
    NoRows { file: String },
    /// A run's chart needs `column`, which the CSV lacks.
    NotARun { column: String },
    /// A sweep's CSV that names no varied key.
    NoVariedKey,
    /// A sweep's varied key with no column.
    NoColumn { column: String },
    /// A sweep whose metrics are the same in every case.
    NothingVaries,
    /// No chart `panel`; the figure has `has`.
    NoPanel { panel: String, has: Vec<String> },
    /// A sweep's CSV `label` among several drawn over each other.
    SweepAmongRuns { label: String },
    /// The run `label`'s own problem.
    Of {
        label: String,
        error: Box<FigureError>,
    },
    /// Drawing (chart `chart`, where one) failed.
    Drawing {
        chart: Option<String>,
        error: String,
    },
    /// Encoding the PNG failed.
    Png(String),
    /// The embedded font does not load.
    Font,
}

impl std::fmt::Display for FigureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FigureError::Read { file, error } => write!(f, "{file}: cannot read: {error}"),
            FigureError::NoHeader { file } => {
                write!(f, "{file}: no header line (is it a cobot CSV?)")
            }
            FigureError::Width {
                file,
                line,
                cells,
                header,
            } => write!(f, "{file}:{line}: {cells} cells, the header has {header}"),
            FigureError::NotANumber {
                file,
                line,
                text,
                column,
            } => write!(
                f,
                "{file}:{line}: `{text}` under `{column}` is not a number"
            ),
            FigureError::NoRows { file } => write!(f, "{file}: no rows"),
            FigureError::NotARun { column } => {
                write!(f, "no `{column}` column: not a cobot run CSV")
            }
            FigureError::NoVariedKey => write!(f, "the sweep CSV names no varied key"),
            FigureError::NoColumn { column } => write!(f, "no `{column}` column"),
            FigureError::NothingVaries => {
                write!(f, "no metric changes across the sweep's cases")
            }
            FigureError::NoPanel { panel, has } => write!(
                f,
                "no chart `{panel}` in this figure (it has: {})",
                has.join(", ")
            ),
            FigureError::SweepAmongRuns { label } => {
                write!(f, "{label}: a sweep's CSV is drawn alone")
            }
            FigureError::Of { label, error } => write!(f, "{label}: {error}"),
            FigureError::Drawing { chart: None, error } => write!(f, "drawing: {error}"),
            FigureError::Drawing {
                chart: Some(chart),
                error,
            } => write!(f, "drawing {chart}: {error}"),
            FigureError::Png(error) => write!(f, "encoding the PNG: {error}"),
            FigureError::Font => write!(f, "the embedded font does not load"),
        }
    }
}

impl std::error::Error for FigureError {}
