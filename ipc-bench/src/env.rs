//! The bench's scratch state: two iceoryx2 runs of their own (one for the channel
//! layer, one for bare iceoryx2), a temp directory for socket paths, and the removal
//! of all of it at the end, on every exit path that unwinds.

use crate::case::{Case, Placement};
use anyhow::{Context, Result};
use std::path::PathBuf;
use swarm::channel::{Bus, Capacity, Ipc};
use swarm::run::{Overrides, RunSpec};

/// Robots the channel services are sized for in the round trips: the thesis
/// topologies' four (so `Capacity::for_robots(4)`, as those runs use).
pub const ROBOTS: usize = 4;

/// Capacity of a case's services with `subscribers` answering processes.
pub fn capacity(subscribers: usize) -> Capacity {
    Capacity::for_robots(ROBOTS.max(subscribers))
}

/// Files and directories removed when dropped (after every port and node is gone).
pub struct Scratch {
    /// The temp directory (run directories, socket paths).
    pub tmp: PathBuf,
    /// The channel layer's run.
    pub chan: RunSpec,
    /// Bare iceoryx2's run (own prefix and root, same configuration).
    pub bare: RunSpec,
}

impl Scratch {
    /// Makes the temp directory and both runs.
    pub fn create() -> Result<Scratch> {
        clear_stale_temp_dirs();
        let tmp = std::env::temp_dir().join(format!("ipc-bench-{}", std::process::id()));
        let chan_dir = tmp.join("channel");
        let bare_dir = tmp.join("iceoryx2");
        std::fs::create_dir_all(&chan_dir).with_context(|| format!("{}", tmp.display()))?;
        std::fs::create_dir_all(&bare_dir)?;
        let chan = RunSpec::create(&chan_dir, Overrides::default())?;
        // Prefixes come from pid and clock: make sure the second differs.
        let mut bare = RunSpec::create(&bare_dir, Overrides::default())?;
        while bare.prefix == chan.prefix {
            let _ = std::fs::remove_dir_all(&bare.root);
            bare = RunSpec::create(&bare_dir, Overrides::default())?;
        }
        Ok(Scratch { tmp, chan, bare })
    }
}

/// Removes the temp directories of benches that died without cleaning up (killed
/// outright); their shared memory goes with `swarm::run::clear_stale_runs`.
fn clear_stale_temp_dirs() {
    let Ok(dir) = std::fs::read_dir(std::env::temp_dir()) else {
        return;
    };
    for e in dir.filter_map(|e| e.ok()) {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name.strip_prefix("ipc-bench-") else {
            continue;
        };
        if pid.parse::<u32>().is_ok() && !std::path::Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        // Includes the `<prefix>..._node.<ver>.global_mgmt` file iceoryx2 leaves per
        // prefix once its last node is gone.
        self.chan.remove_shared_memory();
        self.bare.remove_shared_memory();
        let _ = std::fs::remove_dir_all(&self.tmp);
    }
}

/// What the initiator side of every case needs.
pub struct Env {
    /// The channel layer's node in its run, sized for round trips.
    pub bus: Bus,
    /// A second channel-layer node sized for the fan-out (a `Bus` has one capacity,
    /// and every opener of a service must ask for the same).
    pub fan_bus: Bus,
    /// Bare iceoryx2's node in its run.
    pub node: iceoryx2::node::Node<Ipc>,
    /// The channel layer's run directory.
    pub chan_dir: PathBuf,
    /// Bare iceoryx2's run directory.
    pub bare_dir: PathBuf,
    /// The temp directory.
    pub tmp: PathBuf,
    /// The initiator's CPU.
    pub cpu: usize,
    /// The echo's CPU across cores.
    pub other_cpu: usize,
    /// Datagram size Unix sockets split into.
    pub unix_chunk: usize,
    /// Socket buffer size asked for.
    pub sock_buf: usize,
}

impl Env {
    /// Opens both nodes.
    pub fn open(
        s: &Scratch,
        cpu: usize,
        other_cpu: usize,
        unix_chunk: usize,
        subscribers: usize,
    ) -> Result<Env> {
        let bus = Bus::open(&s.chan, "ipc-bench", capacity(1))?;
        let fan_bus = Bus::open(&s.chan, "ipc-bench-fan", capacity(subscribers))?;
        let node = bare_node(&s.bare, "ipc-bench")?;
        Ok(Env {
            bus,
            fan_bus,
            node,
            chan_dir: s.chan.run_dir.clone(),
            bare_dir: s.bare.run_dir.clone(),
            tmp: s.tmp.clone(),
            cpu,
            other_cpu,
            unix_chunk,
            sock_buf: crate::sock::SOCK_BUF,
        })
    }

    /// The channel-layer node for `case`.
    pub fn bus_for(&self, case: &Case) -> &Bus {
        if case.subscribers > 1 {
            &self.fan_bus
        } else {
            &self.bus
        }
    }

    /// The echo's CPU for `case`.
    pub fn echo_cpu(&self, case: &Case) -> usize {
        match case.placement {
            Placement::Same => self.cpu,
            Placement::Across => self.other_cpu,
        }
    }
}

/// A bare iceoryx2 node in `run`, configured exactly as `Bus::open` configures its
/// node (the run's iceoryx2 config, termination requests handled).
pub fn bare_node(run: &RunSpec, name: &str) -> Result<iceoryx2::node::Node<Ipc>> {
    use iceoryx2::prelude::*;
    let config = run.iceoryx_config().map_err(anyhow::Error::msg)?;
    let node_name: NodeName = name
        .try_into()
        .map_err(|e| anyhow::anyhow!("node name {name:?}: {e:?}"))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Ipc>()
        .map_err(|e| anyhow::anyhow!("iceoryx2 node: {e:?}"))
}
