//! The topology file: one TOML file that says everything about a run.
//!
//! `load` reads and checks a file and gives the SI [`Topology`]; every error names
//! the file, line and column.

mod model;
pub use model::*;

/// Reads and checks a topology file.
pub fn load(path: &std::path::Path) -> Result<Topology, TopologyError> {
    let _ = path;
    unimplemented!("filled in by the topology work")
}

/// What is wrong with a topology file, and where.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct TopologyError {
    pub message: String,
}
