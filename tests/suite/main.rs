//! The integration tests, one binary: each module a theme, `common` the helpers they share.

mod common;

mod browser;
mod cli;
mod closed_loop;
mod energy;
mod faults;
mod fixtures;
mod free_mode;
mod fuzz_worlds;
mod golden;
mod human;
mod live;
mod mismatch;
mod obstacles;
mod payload;
mod physics;
mod plot;
mod python;
mod recording;
mod reliability;
mod schema;
mod serial;
mod slurm;
mod step_api;
mod sweep_cli;
mod transformations;
mod turning;
