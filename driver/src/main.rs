//! The driver process: the thesis's Driver, "the commander on what formation the
//! robots shall take"; it "only sends information and never receives any". It
//! publishes the topology's whole `[[driver]]` schedule on `driver/goal` once, each
//! command stamped with its simulated time, then waits until asked to leave. The
//! agents keep the commands and take each at its time (`swarm::goal`), so a lockstep
//! run takes them at the same steps every time. A restarted driver publishes the same
//! list again; the agents take each command once.
//!
//! It reads no channel: while it waits it hands its list to subscribers that joined
//! since (iceoryx2 gives a late subscriber the history only when the publisher sends
//! or calls `update_connections`), every 2 ms, so that a restarted agent learns the
//! schedule at once; and it beats on `driver/status` as every process does.

use anyhow::{bail, Result};
use clap::Parser;
use std::process::ExitCode;
use std::time::Duration;
use swarm::channel::{Bus, Capacity, Heartbeat};
use swarm::channels;
use swarm::goal::{list_records, schedule, MAX_GOAL_RECORDS};
use swarm::msg::{self, Goal, GoalSource, Header};
use swarm::process::{DriverArgs, Process};
use swarm::run::RunSpec;

/// How often it hands its list to subscribers that joined since.
const HAND_OVER: Duration = Duration::from_millis(2);

fn main() -> ExitCode {
    swarm::channel::handle_termination_signals();
    let args = DriverArgs::parse();
    swarm::run::exit_code(&Process::Driver.to_string(), run(&args))
}

fn run(args: &DriverArgs) -> Result<()> {
    let spec = RunSpec::load(&args.run)?;
    let topo = spec.topology()?;
    if topo.driver.is_empty() {
        bail!(
            "{} has no [[driver]] schedule: nothing to drive",
            spec.run_dir.join(swarm::run::TOPOLOGY_FILE).display()
        );
    }
    let name = Process::Driver.to_string();
    let _lock = swarm::run::lock_or_exit(&spec.run_dir, &name)?;
    swarm::latency::set_enabled(topo.ipc.measure);
    let bus = Bus::open(&spec, &name, Capacity::for_robots(topo.robots.len()))?;
    let list = schedule(&topo.driver);
    let records = list_records(&list).map_err(anyhow::Error::msg)?;
    let goal = bus.publish_slice(&channels::DRIVER_GOAL, MAX_GOAL_RECORDS)?;
    let mut status = Heartbeat::new(&bus, Process::Driver)?;
    goal.send_copy_waking(
        Goal::new(Header::new(0, 0, msg::SENDER_DRIVER), GoalSource::Driver),
        &records,
    )?;
    status.published()?;
    for c in &list {
        eprintln!("{name}: command {}: {}", c.number, c.describe());
    }
    status.phase(msg::Phase::Ready)?;
    loop {
        if !bus.sleep(HAND_OVER) || bus.terminating() {
            break;
        }
        goal.update_connections()?;
        status.beat()?;
    }
    let _ = status.phase(msg::Phase::Stopping);
    Ok(())
}
