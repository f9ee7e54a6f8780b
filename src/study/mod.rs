//! Work over many runs or over a finished run: sweeps with replicates, the
//! growth story of one particle, and figures. May use everything below it;
//! only `main.rs` stands above it.

pub mod plot;
pub mod run_plot;
pub mod slurm;
pub mod story;
pub mod story_plot;
pub mod sweep;
pub mod text;
