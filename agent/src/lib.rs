//! The pure logic of an agent: one per robot, the thesis' "Server" (the
//! robot's own pose estimate) and "Client" (the control law) of its
//! architecture (section 4.6). No I/O here: `main.rs` feeds these parts from
//! the channels and publishes what they return.
//!
//! A control step goes through three modules in turn:
//!
//! 1. [`estimate`]: an [`estimate::Estimator`] takes every odometry reading
//!    and every (late) camera fix of the robot's marker and answers the
//!    robot's pose; this is what the agent publishes to its out-neighbours.
//! 2. [`laws`]: [`laws::control`] takes that position, the in-neighbours'
//!    published positions (and, for the avoidance law, the other robots'), the
//!    robot's region and the run's [`swarm::topology::Algorithm`], and gives
//!    the single-integrator command `u` (m/s).
//! 3. [`drive`]: [`drive::unicycle`] turns `u` into forward speed and turn
//!    rate (the thesis' conversion, with look-ahead `L`), [`drive::wheel_speeds`]
//!    into saturated wheel speeds for the Create. An ideal robot takes `u` itself.
//!
//! The law is fed the robot's centre, as the thesis does ("the position vector of
//! a robot"; the camera's marker sits there), not the point `L` ahead that the
//! conversion moves exactly: the regions and the criterion are about where the
//! robots are (see `brain`'s test `the_law_sees_the_robots_centre_not_its_look_ahead_point`).
//!
//! ```
//! use agent::{drive, laws};
//! use nalgebra::{Isometry2, Point2, Vector2};
//! use swarm::geometry::Region;
//! use swarm::topology::{Algorithm, Law};
//!
//! let algorithm = Algorithm {
//!     law: Law::Scaled,
//!     alpha_m_s: 0.02,
//!     beta_per_s: 0.1,
//!     lookahead_m: 0.17,
//!     vision_radius_m: 2.0,
//!     safe_distance_m: 1.0,
//!     boundary_layer_m: None,
//!     zone_offset: Default::default(),
//!     formation: None,
//! };
//! // Heading +x, already inside its region (a disc at the origin).
//! let pose = Isometry2::new(Vector2::new(0.0, 0.0), 0.0);
//! let region = Region::Circle { center: Point2::new(0.0, 0.0), radius: 0.5 };
//! let neighbours = [laws::Peer { id: 2, position: Point2::new(1.0, 1.0), offset: Vector2::zeros() }];
//! let u = laws::control(&laws::LawInputs {
//!     id: 1,
//!     position: Point2::from(pose.translation.vector),
//!     offset: Vector2::zeros(),
//!     region: &region,
//!     neighbours: &neighbours,
//!     others: &[],
//!     algorithm: &algorithm,
//! });
//! assert_eq!(u, Vector2::new(0.02, 0.02));
//! let wheels = drive::wheel_speeds(&drive::unicycle(&u, 0.0, algorithm.lookahead_m), 0.26, 0.5);
//! assert!(wheels.right_m_s > wheels.left_m_s); // turning left, towards +y
//! ```
//!
//! Everything is deterministic (no randomness at all) and in SI units; bad
//! input is rejected with an error or clamped, as each function documents,
//! never a panic.

#![warn(missing_docs)]

pub mod brain;
pub mod circle;
pub mod drive;
pub mod estimate;
pub mod formation;
pub mod frames;
pub mod laws;
pub mod line;
pub mod perceive;
pub mod walls;
pub use brain::Brain;
