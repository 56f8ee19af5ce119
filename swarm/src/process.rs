//! The processes of a run as the others know them: the one place for a process's
//! name (logs, locks, `status`, the control verbs, latency pairs, the supervision
//! policy it falls under), its program, the arguments it takes, the status channel it
//! beats on and the sender id in its messages' headers.
//!
//! The supervisor builds a child's command line with [`Process::args`]; the child
//! reads it with the [`WorldArgs`], [`CameraArgs`] or [`AgentArgs`] parser: both ends
//! of the contract are here, and a test holds them together.

use crate::msg::{
    SENDER_CAMERA, SENDER_DRIVER, SENDER_RECORDER, SENDER_REPLAY, SENDER_SUPERVISOR, SENDER_WORLD,
};
use std::ffi::OsString;
use std::fmt;
use std::path::{Path, PathBuf};

/// A process the supervisor starts (and restarts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Process {
    World,
    Camera,
    /// The agent of the robot with this id.
    Agent(u32),
    /// Writes every channel of the run into `recording.mcap` (`[record]`).
    Recorder,
    /// Publishes a recording again on a fresh run's channels (`supervisor replay`):
    /// the one process of a replay run.
    Replay,
    /// The thesis's Driver: publishes the topology's `[[driver]]` schedule on
    /// `driver/goal` and reads nothing.
    Driver,
}

/// A kind of process, as a channel's declaration names its readers
/// ([`crate::channels`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    World,
    Camera,
    Agent,
    Supervisor,
    Recorder,
    /// Reads no channel: it publishes what it replays.
    Replay,
    /// Reads no channel: it publishes the driver's commands.
    Driver,
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Role::World => "the world",
            Role::Camera => "the camera",
            Role::Agent => "an agent",
            Role::Supervisor => "the supervisor",
            Role::Recorder => "the recorder",
            Role::Replay => "the replay",
            Role::Driver => "the driver",
        })
    }
}

/// How an agent's name starts: `agent-3`.
const AGENT_PREFIX: &str = "agent-";

impl Process {
    /// Its kind.
    pub fn role(self) -> Role {
        match self {
            Process::World => Role::World,
            Process::Camera => Role::Camera,
            Process::Agent(_) => Role::Agent,
            Process::Recorder => Role::Recorder,
            Process::Replay => Role::Replay,
            Process::Driver => Role::Driver,
        }
    }

    /// The process named `name` (`world`, `camera`, `agent-3`), as [`Display`]
    /// writes it; `None` for any other text.
    ///
    /// [`Display`]: fmt::Display
    pub fn parse(name: &str) -> Option<Process> {
        match name {
            "world" => Some(Process::World),
            "camera" => Some(Process::Camera),
            "recorder" => Some(Process::Recorder),
            "replay" => Some(Process::Replay),
            "driver" => Some(Process::Driver),
            _ => {
                let id = name.strip_prefix(AGENT_PREFIX)?;
                // `agent-03` or `agent-+3` would name agent 3 twice.
                let id: u32 = id.parse().ok()?;
                (id.to_string() == name[AGENT_PREFIX.len()..]).then_some(Process::Agent(id))
            }
        }
    }

    /// The program's file name, beside the supervisor's.
    pub fn program(self) -> &'static str {
        match self {
            Process::World => "world",
            Process::Camera => "camera",
            Process::Agent(_) => "agent",
            Process::Recorder => "recorder",
            Process::Replay => "replayer",
            Process::Driver => "driver",
        }
    }

    /// The `sender` of its messages' headers.
    pub fn sender(self) -> u32 {
        match self {
            Process::World => SENDER_WORLD,
            Process::Camera => SENDER_CAMERA,
            Process::Agent(id) => id,
            Process::Recorder => SENDER_RECORDER,
            Process::Replay => SENDER_REPLAY,
            Process::Driver => SENDER_DRIVER,
        }
    }

    /// The process on the wire: (kind, robot id or 0).
    pub fn wire(self) -> (u32, u32) {
        match self {
            Process::World => (0, 0),
            Process::Camera => (1, 0),
            Process::Agent(id) => (2, id),
            Process::Recorder => (3, 0),
            Process::Replay => (4, 0),
            Process::Driver => (5, 0),
        }
    }

    /// The process [`Process::wire`] wrote; `None` for an unknown kind.
    pub fn from_wire(kind: u32, id: u32) -> Option<Process> {
        Some(match kind {
            0 => Process::World,
            1 => Process::Camera,
            2 => Process::Agent(id),
            3 => Process::Recorder,
            4 => Process::Replay,
            5 => Process::Driver,
            _ => return None,
        })
    }

    /// Whether a replacement takes up the dead one's state (`--resume FILE`).
    pub fn resumes(self) -> bool {
        matches!(self, Process::World | Process::Camera)
    }

    /// Its command line after the program: `--run DIR`, an agent's `--id N`, and
    /// `--resume FILE` for a replacement world or camera.
    pub fn args(self, run: &Path, resume: Option<&Path>) -> Vec<OsString> {
        let mut args: Vec<OsString> = vec!["--run".into(), run.into()];
        if let Process::Agent(id) = self {
            args.extend(["--id".into(), id.to_string().into()]);
        }
        if let Some(file) = resume.filter(|_| self.resumes()) {
            args.extend(["--resume".into(), file.into()]);
        }
        args
    }
}

impl fmt::Display for Process {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Process::World => f.write_str("world"),
            Process::Camera => f.write_str("camera"),
            Process::Agent(id) => write!(f, "{AGENT_PREFIX}{id}"),
            Process::Recorder => f.write_str("recorder"),
            Process::Replay => f.write_str("replay"),
            Process::Driver => f.write_str("driver"),
        }
    }
}

/// Who sent a message with header `sender`: `world`, `camera`, `supervisor`, or
/// an agent (robot ids are below the others, see the topology's limits).
pub fn sender_name(sender: u32) -> String {
    match sender {
        SENDER_WORLD => Process::World.to_string(),
        SENDER_CAMERA => Process::Camera.to_string(),
        SENDER_SUPERVISOR => "supervisor".into(),
        SENDER_RECORDER => Process::Recorder.to_string(),
        SENDER_REPLAY => Process::Replay.to_string(),
        SENDER_DRIVER => Process::Driver.to_string(),
        id => Process::Agent(id).to_string(),
    }
}

/// The world's command line.
#[derive(Debug, clap::Parser)]
#[command(about = "The world process of a swarm run (started by the supervisor)")]
pub struct WorldArgs {
    /// The run directory.
    #[arg(long)]
    pub run: PathBuf,
    /// Take up from this state (a dead world's last, as JSON) instead of the start.
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
}

/// The camera's command line.
#[derive(Debug, clap::Parser)]
#[command(about = "The camera process of a swarm run (started by the supervisor)")]
pub struct CameraArgs {
    /// The run directory.
    #[arg(long)]
    pub run: PathBuf,
    /// Go on from this dead camera's last frame (its totals, as JSON).
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
}

/// The recorder's command line.
#[derive(Debug, clap::Parser)]
#[command(about = "The recorder process of a swarm run (started by the supervisor)")]
pub struct RecorderArgs {
    /// The run directory.
    #[arg(long)]
    pub run: PathBuf,
}

/// The driver's command line.
#[derive(Debug, clap::Parser)]
#[command(
    about = "The driver process of a swarm run: publishes the topology's [[driver]] schedule (started by the supervisor)"
)]
pub struct DriverArgs {
    /// The run directory.
    #[arg(long)]
    pub run: PathBuf,
}

/// An agent's command line.
#[derive(Debug, clap::Parser)]
#[command(about = "One robot's agent process in a swarm run")]
pub struct AgentArgs {
    /// The run directory.
    #[arg(long)]
    pub run: PathBuf,
    /// The robot this agent drives, as in the topology file.
    #[arg(long)]
    pub id: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn line(p: Process, resume: Option<&Path>) -> Vec<OsString> {
        let mut line = vec![OsString::from(p.program())];
        line.extend(p.args(Path::new("/runs/a b"), resume));
        line
    }

    #[test]
    fn every_process_reads_the_command_line_the_supervisor_writes() {
        let file = Path::new("/runs/a b/resume/world.json");
        let w = WorldArgs::try_parse_from(line(Process::World, Some(file))).unwrap();
        assert_eq!(
            (w.run.as_path(), w.resume.as_deref()),
            (Path::new("/runs/a b"), Some(file))
        );
        let w = WorldArgs::try_parse_from(line(Process::World, None)).unwrap();
        assert_eq!(w.resume, None);
        let c = CameraArgs::try_parse_from(line(Process::Camera, Some(file))).unwrap();
        assert_eq!(c.resume.as_deref(), Some(file));
        // An agent takes no state up: a resume file is not passed to it.
        let a = AgentArgs::try_parse_from(line(Process::Agent(12), Some(file))).unwrap();
        assert_eq!((a.run.as_path(), a.id), (Path::new("/runs/a b"), 12));
        let r = RecorderArgs::try_parse_from(line(Process::Recorder, Some(file))).unwrap();
        assert_eq!(r.run.as_path(), Path::new("/runs/a b"));
    }

    #[test]
    fn names_are_written_and_read_back_one_to_one() {
        for p in [
            Process::World,
            Process::Camera,
            Process::Agent(0),
            Process::Agent(4_000),
            Process::Recorder,
            Process::Replay,
            Process::Driver,
        ] {
            assert_eq!(Process::parse(&p.to_string()), Some(p));
            let (kind, id) = p.wire();
            assert_eq!(Process::from_wire(kind, id), Some(p));
            assert_eq!(sender_name(p.sender()), p.to_string());
        }
        assert_eq!(Process::Agent(3).to_string(), "agent-3");
        for bad in [
            "", "agent-", "agent-03", "agent-+3", "agent-x", "agent-3 ", "Agent-3", "worlds",
        ] {
            assert_eq!(Process::parse(bad), None, "{bad:?}");
        }
        assert_eq!(sender_name(SENDER_SUPERVISOR), "supervisor");
    }
}
