//! The parts of Rerun's SDK the recordings use, under one name: `re_sdk` (the
//! recording stream, its sinks, blueprints, spawning the viewer) and the types
//! it logs. The `rerun` facade crate would bring the same names with a data
//! store, a query engine and a catalogue client the program never uses.

pub use re_sdk::log::TimeColumn;
pub use re_sdk::*;
pub use re_sdk_types::archetypes::*;
pub use re_sdk_types::components::{Color, MediaType, TextLogLevel};
pub use re_sdk_types::datatypes::{Angle, RotationAxisAngle};
pub use re_sdk_types::{archetypes, components, datatypes};
