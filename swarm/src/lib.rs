//! The shared vocabulary of the swarm: message types, channels, the clock, the
//! topology model and geometry. Every process crate depends on this one and on
//! no other process crate.

pub mod geometry;
pub mod rng;
pub mod topology;
