//! The shared vocabulary of the swarm: message types, channels, the clock, the
//! topology model and geometry. Every process crate depends on this one and on
//! no other process crate; processes meet only through the channels defined here.
//!
//! - [`topology`]: the topology file, loaded into an SI [`topology::Topology`].
//! - [`geometry`]: convex regions, projections, the team optimum.
//! - [`lines`], [`circles`]: the fitted line and circle of a formation, and its
//!   figures.
//! - [`msg`]: the payload of every channel; [`channels`]: every channel, declared
//!   once (name, payload, how each process reads it); [`channel`]: typed iceoryx2
//!   ports.
//! - [`process`]: the processes of a run: names, programs, arguments, senders.
//! - [`run`]: per-run isolation (iceoryx2 prefix and root) and cleanup; [`resume`]:
//!   what a restarted world or camera takes up; [`report`]: the processes' final
//!   reports, and how every file of a run is written (atomically, errors naming it).
//! - [`rng`]: random streams keyed by (seed, process, stream); [`time`]: clocks.
//! - [`wake`]: how a receiver waits for messages (`[ipc] wake` of the topology).

pub mod channel;
pub mod channels;
pub mod circles;
pub mod geometry;
pub mod goal;
pub mod latency;
pub mod lens;
pub mod lines;
pub mod msg;
pub mod process;
pub mod report;
pub mod resume;
pub mod rng;
pub mod run;
pub mod time;
pub mod topology;
pub mod wake;
