//! The run's pictures as PNG, drawn as the two reference works draw their results:
//! the field with every robot's region, the team optimum and the paths; the team
//! at a few instants, "(a)" to "(f)"; and over simulated time the distance to the
//! optimum, the closest approach of two robots and each robot's estimation error.
//!
//! How it fits together: [`RunData`] is what a recording holds (the topology, every
//! `world/state`, every valid `robot/{id}/pose`). [`render`] turns it into
//! [`Pictures`]: RGB buffers, and the pictures left out with the reason (no
//! estimates, a single robot). [`Pictures::write`] encodes them as PNG into a
//! directory, each file written atomically; [`draw`] is the two in one call.
//!
//! - `data`: what is plotted, as plain numbers: the states in time order, the
//!   optimum, the team mean's distance, the closest approach, the errors.
//! - `canvas`: the pixel buffer, the font, the equal-aspect chart of the floor,
//!   the colours, shapes; `view`: the rectangle in view and the clipping to it
//!   (plotters is handed nothing outside its chart); `legend`: markers and legends.
//! - `field`: `paths.png` and `panels.png`, the floor seen from above (a circle
//!   formation's `paths.png` with its fitted and its desired circle).
//! - `series`: `distance.png` (a formation's `line.png` or `circle.png` instead),
//!   `separation.png` and `error.png`.
//!
//! Everything is in metres and seconds. The text is drawn with the DejaVu Sans the
//! crate ships (`assets/`), so that a picture looks the same on every machine and
//! needs no system font.
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use recorder::plot::{render, RunData};
//! use swarm::msg::RobotTruth;
//!
//! let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../topologies/thesis-circles.toml");
//! let topology = swarm::topology::load(file.as_ref())?;
//! // One world state: every robot at its start.
//! let start = topology.robots.iter().map(|r| RobotTruth {
//!     id: r.id,
//!     x_m: r.start.x,
//!     y_m: r.start.y,
//!     heading_rad: r.start_heading_rad,
//!     ..Default::default()
//! });
//! let run = RunData { truth: vec![(0.0, start.collect())], topology, estimates: Default::default() };
//! let pictures = render(&run, &[])?;
//! assert_eq!(pictures.drawn.len(), 4);
//! assert_eq!((pictures.skipped[0].name, pictures.skipped[0].why.as_str()), ("error.png", "no pose estimates"));
//! // pictures.write(out_dir)? writes them as PNG.
//! # Ok(()) }
//! ```

mod canvas;
mod data;
mod field;
mod legend;
mod series;
mod view;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use swarm::msg::{PoseMsg, RobotTruth};
use swarm::topology::Topology;

/// What the pictures are drawn from: a run as its recording holds it.
#[derive(Debug, Clone)]
pub struct RunData {
    /// Regions, field, robots (with their body radius) and the graph.
    pub topology: Topology,
    /// Every `world/state` in order: simulated time in s, and every robot's true
    /// pose. They are taken in time order (a stable sort) whatever order they come
    /// in; a time or coordinate that is not finite, or beyond what a run can hold
    /// (1e12 s, 10,000 km), counts as not recorded.
    pub truth: Vec<(f64, Vec<RobotTruth>)>,
    /// `robot/{id}/pose` messages with `valid == 1`, per robot id, in order:
    /// (simulated time in s, message).
    pub estimates: BTreeMap<u32, Vec<(f64, PoseMsg)>>,
}

/// Why no picture could be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Making the directory or writing a file failed; the message names the path.
    #[error("{1}")]
    Io(PathBuf, std::io::Error),
    /// The run has nothing to draw at all (no world state).
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// The instants asked for the panels are not usable.
    #[error("panel instants: {0}")]
    Instants(String),
    /// Plotters failed (the font, or the backend): a defect, not bad input.
    #[error("drawing {0}: {1}")]
    Draw(&'static str, String),
    /// The PNG encoder failed.
    #[error("encoding {0} as PNG: {1}")]
    Encode(&'static str, String),
}

/// One picture, drawn: `width * height` pixels, 3 bytes (R, G, B) each, row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    /// Its file name (`paths.png`, ...).
    pub name: &'static str,
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// A picture not drawn because the run has no data for it (not an error).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Skipped {
    /// The file name it would have had.
    pub name: &'static str,
    /// Why, in a sentence: `"no pose estimates"`, `"one robot: no pair"`.
    pub why: String,
}

/// Every picture of a run: those drawn, in the order of the module doc, and those
/// left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Pictures {
    pub drawn: Vec<Picture>,
    pub skipped: Vec<Skipped>,
}

/// How many panels `panels.png` shows when no instants are given: the first state,
/// the last, and four spread evenly between.
pub const DEFAULT_PANELS: usize = 6;
/// The most instants `panels.png` takes (labelled "(a)" to "(z)").
pub const MAX_PANELS: usize = 26;

/// Draws every picture of `run` into memory. `at`: the simulated instants of the
/// panels (each shows the recorded state nearest to it, labelled with that state's
/// time); empty = [`DEFAULT_PANELS`] instants spread from the first to the last
/// state. A picture whose data is absent is in [`Pictures::skipped`] with the reason.
///
/// Errors: no world state, or none with a usable time ([`PlotError::Empty`]); an instant
/// that is not finite, or more than [`MAX_PANELS`] of them ([`PlotError::Instants`]).
pub fn render(run: &RunData, at: &[f64]) -> Result<Pictures, PlotError> {
    if run.truth.is_empty() {
        return Err(PlotError::Empty("the run has no world state".into()));
    }
    let scene = data::Scene::new(run)?;
    if let Some(t) = at.iter().find(|t| !t.is_finite()) {
        return Err(PlotError::Instants(format!("{t} s is not a time")));
    }
    if at.len() > MAX_PANELS {
        return Err(PlotError::Instants(format!(
            "{} asked, at most {MAX_PANELS}",
            at.len()
        )));
    }
    let mut pictures = Pictures {
        drawn: Vec::new(),
        skipped: Vec::new(),
    };
    // A formation has a line or a circle to judge, not an optimum to reach.
    let goal = if scene.circle {
        series::circle(&scene)
    } else if scene.formation {
        series::line(&scene)
    } else {
        series::distance(&scene)
    };
    let outcomes = [
        field::paths(&scene),
        field::panels(&scene, at),
        goal,
        series::separation(&scene),
        series::error(&scene),
    ];
    for outcome in outcomes {
        match outcome? {
            Ok(picture) => pictures.drawn.push(picture),
            Err(skipped) => pictures.skipped.push(skipped),
        }
    }
    Ok(pictures)
}

impl Pictures {
    /// Writes every drawn picture into `out_dir` (made if missing) as PNG, each
    /// atomically (a temporary file, then a rename); returns the paths written, in
    /// order. A picture skipped now is not written, and a file of that name left
    /// there by an earlier call stays.
    pub fn write(&self, out_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
        std::fs::create_dir_all(out_dir).map_err(|e| {
            let named = std::io::Error::new(
                e.kind(),
                format!("making the directory {}: {e}", out_dir.display()),
            );
            PlotError::Io(out_dir.to_path_buf(), named)
        })?;
        let mut written = Vec::with_capacity(self.drawn.len());
        for picture in &self.drawn {
            let path = out_dir.join(picture.name);
            let bytes = picture.png()?;
            // The error names the file already.
            swarm::report::write_atomic(&path, &bytes)
                .map_err(|e| PlotError::Io(path.clone(), e))?;
            written.push(path);
        }
        Ok(written)
    }
}

impl Picture {
    /// The picture as a PNG file's bytes (8-bit RGB).
    pub fn png(&self) -> Result<Vec<u8>, PlotError> {
        let fail = |e: png::EncodingError| PlotError::Encode(self.name, e.to_string());
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        // Paeth on every row: these pictures come out a third of the size of the
        // default filter's (Sub), as fast; choosing per row gains 5% for twice the time.
        encoder.set_filter(png::FilterType::Paeth);
        encoder.set_adaptive_filter(png::AdaptiveFilterType::NonAdaptive);
        let mut writer = encoder.write_header().map_err(fail)?;
        writer.write_image_data(&self.rgb).map_err(fail)?;
        writer.finish().map_err(fail)?;
        Ok(bytes)
    }
}

/// Draws every picture into `out_dir` (created if missing); returns the paths
/// written. `at`: simulated instants for the body panels; empty = six instants
/// spread from first to last state. A picture without data (no estimates, a single
/// robot) is left out of the list; [`render`] says which and why.
pub fn draw(run: &RunData, at: &[f64], out_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    render(run, at)?.write(out_dir)
}

/// A picture drawn, or why not.
type Outcome = Result<Result<Picture, Skipped>, PlotError>;
