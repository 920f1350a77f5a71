//! What a run writes, beside the simulation that steps it: the registry of its
//! columns, the CSV (under a partial name until complete), a sink on a thread
//! of its own, the metrics and the summary they make.

mod background;
pub mod columns;
mod csv;
mod metrics;
mod summary;

pub use background::Background;
pub use csv::{CsvSink, PartialFile};
pub use metrics::{EventCount, Metrics, MetricsConfig, Person, Summary};
