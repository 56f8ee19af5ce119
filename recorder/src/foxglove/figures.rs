//! The run's figures over time (`swarm.Figures`, schema `assets/swarm/Figures.json`),
//! for Foxglove's Plot panel.

use super::types::Time;
use nalgebra::{Point2, Vector2};
use serde::Serialize;
use swarm::msg::{RobotTruth, WorldStateHeader};

/// One world state's figures. A figure that cannot be computed is left out of the JSON
/// (not written as null, which a plot would not take for a gap).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figures {
    /// Simulated time of the state.
    pub timestamp: Time,
    /// Robots of the state with a finite position: the ones the figures are of.
    pub robots: u32,
    /// Distance from the mean of `x_i + h_i` (position plus zone offset, zero but
    /// under law 3.1, whose offset points are what meets) to the team optimum.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub team_mean_to_optimum_m: Option<f64>,
    /// Smallest centre distance between two robots in this state.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closest_centres_m: Option<f64>,
    /// That pair's gap between bodies: centre distance less both radii (negative
    /// while they overlap).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closest_gap_m: Option<f64>,
    /// That pair's ids, the smaller first.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closest_pair: Option<[u32; 2]>,
    /// The world's smallest centre distance so far in the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_separation_m: Option<f64>,
    /// The world's contact events so far in the run.
    pub contacts: u64,
}

/// A robot of the state, with what the topology says of it.
pub(super) struct Placed {
    pub id: u32,
    pub at: Point2<f64>,
    pub offset: Vector2<f64>,
    pub radius_m: f64,
}

impl Placed {
    /// `robot` with its zone offset and body radius, if its position is finite.
    pub fn of(robot: &RobotTruth, offset: Vector2<f64>, radius_m: f64) -> Option<Placed> {
        let at = Point2::new(robot.x_m, robot.y_m);
        at.iter().all(|c| c.is_finite()).then_some(Placed {
            id: robot.id,
            at,
            offset,
            radius_m,
        })
    }
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The figures of one state: `robots` are its robots with a finite position.
pub(super) fn figures(
    state: &WorldStateHeader,
    robots: &[Placed],
    optimum: Option<Point2<f64>>,
) -> Figures {
    let n = robots.len();
    let mean = (n > 0).then(|| {
        let sum: Vector2<f64> = robots.iter().map(|r| r.at.coords + r.offset).sum();
        Point2::from(sum / n as f64)
    });
    let team_mean_to_optimum_m = match (mean, optimum) {
        (Some(mean), Some(optimum)) => finite((mean - optimum).norm()),
        _ => None,
    };
    // All pairs: a few hundred robots at most, and the views are decimated.
    let mut closest: Option<(f64, &Placed, &Placed)> = None;
    for (i, a) in robots.iter().enumerate() {
        for b in &robots[i + 1..] {
            let d = (a.at - b.at).norm();
            if d.is_finite() && closest.is_none_or(|(best, _, _)| d < best) {
                closest = Some((d, a, b));
            }
        }
    }
    let gap = |(d, a, b): (f64, &Placed, &Placed)| finite(d - a.radius_m - b.radius_m);
    Figures {
        timestamp: Time::from_ns(state.header.sim_time_ns),
        robots: u32::try_from(n).unwrap_or(u32::MAX),
        team_mean_to_optimum_m,
        closest_centres_m: closest.map(|(d, _, _)| d),
        closest_gap_m: closest.and_then(gap),
        closest_pair: closest.map(|(_, a, b)| [a.id.min(b.id), a.id.max(b.id)]),
        min_separation_m: finite(state.min_separation_m).filter(|d| *d >= 0.0),
        contacts: state.contacts,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn placed(id: u32, x: f64, y: f64) -> Placed {
        Placed {
            id,
            at: Point2::new(x, y),
            offset: Vector2::zeros(),
            radius_m: 0.1,
        }
    }

    #[test]
    fn the_closest_pair_and_the_mean_are_found() {
        let state = WorldStateHeader {
            min_separation_m: f64::INFINITY,
            contacts: 2,
            ..Default::default()
        };
        let robots = [
            placed(4, 0.0, 0.0),
            placed(2, 3.0, 0.0),
            placed(7, 0.0, 0.5),
        ];
        let f = figures(&state, &robots, Some(Point2::new(1.0, 1.0 / 6.0)));
        assert!(f.team_mean_to_optimum_m.is_some_and(|d| d < 1e-12), "{f:?}");
        assert_eq!(f.closest_centres_m, Some(0.5));
        assert_eq!(f.closest_pair, Some([4, 7]));
        assert!(f.closest_gap_m.is_some_and(|g| (g - 0.3).abs() < 1e-12));
        assert_eq!(f.min_separation_m, None, "infinite: none yet");
        assert_eq!(f.contacts, 2);
        let one = figures(&state, &robots[..1], None);
        assert_eq!((one.closest_pair, one.team_mean_to_optimum_m), (None, None));
        let json = serde_json::to_value(&one).unwrap_or_default();
        assert!(json.get("closest_pair").is_none(), "{json}");
    }
}
