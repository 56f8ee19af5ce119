//! Convex regions, the exact Euclidean projection onto each, and the team optimum.
//!
//! Everything here is in metres. `Region::project` is the `P_X` of the rendezvous
//! laws (thesis eq. 2.2); `team_optimum` is the point the whole team should meet at,
//! `argmin_x sum_i w_i dist(x, X_i)^2`.

use nalgebra::{Point2, Vector2};

/// A closed convex region of the floor, in metres.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "shape", rename_all = "lowercase")]
pub enum Region {
    /// A disc.
    Circle { center: Point2<f64>, radius: f64 },
    /// An ellipse with semi-axes `a` (along `orientation_rad`) and `b`.
    Ellipse {
        center: Point2<f64>,
        a: f64,
        b: f64,
        orientation_rad: f64,
    },
    /// An axis-aligned box.
    Box { min: Point2<f64>, max: Point2<f64> },
    /// A convex polygon, vertices counter-clockwise.
    Polygon { vertices: Vec<Point2<f64>> },
}

impl Region {
    /// The point of the region closest to `p` (`p` itself when inside).
    pub fn project(&self, p: &Point2<f64>) -> Point2<f64> {
        let _ = p;
        unimplemented!("filled in by the geometry work")
    }
}

/// `argmin_x sum_i w_i dist(x, X_i)^2` (all weights 1 when `weights` is `None`).
pub fn team_optimum(regions: &[Region], weights: Option<&[f64]>) -> Point2<f64> {
    let _ = (regions, weights, Vector2::<f64>::zeros());
    unimplemented!("filled in by the geometry work")
}
