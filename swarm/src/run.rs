//! Per-run isolation: every run (and every test) has its own iceoryx2 prefix and
//! root path, written once by the supervisor into `run.json` in the run directory
//! and read by every process of the run. The owner removes the run's shared memory
//! when it ends; a later run removes what a dead owner left behind.

use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};

/// Where runs keep their iceoryx2 root directories, `swarm-run-<id>/`: on tmpfs, as
/// the shared memory is. iceoryx2 writes and fsyncs small files there whenever a node
/// or port comes or goes; on a disk that cost a restarted agent more than half of its
/// time to rejoin (BENCHMARKS.md).
pub const RUNS_ROOT: &str = "/dev/shm";
/// Name of a run's root directory in [`RUNS_ROOT`], before its id.
const ROOT_PREFIX: &str = "swarm-run-";
/// Name of a root being made, before its id.
const STAGING_PREFIX: &str = "swarm-stage-";
/// Where POSIX shared memory lives on Linux.
pub const SHM_DIR: &str = "/dev/shm";
/// How long a process waits for a service that another is creating.
pub const CREATION_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(30);
/// Name of the run description in a run directory.
pub const RUN_FILE: &str = "run.json";

/// The identity of one run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunSpec {
    /// iceoryx2 file prefix; every shared-memory file of the run starts with it.
    pub prefix: String,
    /// iceoryx2 root path (static service and node files).
    pub root: PathBuf,
    /// The run directory (logs, topology copy, summary).
    pub run_dir: PathBuf,
    /// The supervisor that owns the run.
    pub owner_pid: u32,
    /// Command-line overrides of the topology file, applied by every process.
    pub overrides: Overrides,
}

/// What `supervisor run` flags change in the topology file.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Overrides {
    /// `--duration`, simulated seconds.
    pub duration_s: Option<f64>,
    /// `--mode`.
    pub lockstep: Option<bool>,
    /// `--rate`.
    pub rate: Option<f64>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--no-record`: `Some(false)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record: Option<bool>,
    /// `supervisor replay`: the run is a recording published again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<Replay>,
}

/// What a replay run publishes again, and how.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Replay {
    /// A run directory (every segment) or one `.mcap` file.
    pub recording: PathBuf,
    /// Wall-clock speed against the recording's: 2 takes half the time.
    pub rate: f64,
    /// Simulated seconds of the recording to start at, and to end at.
    pub from_s: Option<f64>,
    pub to_s: Option<f64>,
    /// Over again from the start until stopped.
    pub looped: bool,
}

impl Overrides {
    /// Applies the overrides to a loaded topology. The timing they make is not checked
    /// here: the caller checks it with [`crate::topology::check_timing`], the rule the
    /// file's `[time]` obeys.
    pub fn apply(&self, topo: &mut crate::topology::Topology) {
        use crate::topology::Mode;
        if let Some(d) = self.duration_s {
            topo.timing.duration_s = d;
        }
        if let Some(l) = self.lockstep {
            topo.timing.mode = if l { Mode::Lockstep } else { Mode::Realtime };
        }
        if let Some(r) = self.rate {
            topo.timing.rate = r;
        }
        if let Some(s) = self.seed {
            topo.seed = s;
        }
        if let Some(r) = self.record {
            topo.record.enabled = r;
        }
    }
}

/// Name of the topology copy in a run directory.
pub const TOPOLOGY_FILE: &str = "topology.toml";

fn unique_prefix() -> String {
    // The pid (below 2^22 on Linux) tells apart the runs of live processes; a counter
    // those of one process; a few bits of the clock make a dead process's leftovers
    // unlikely to bear a reused pid's next id, and `create` refuses one that does.
    // Short enough for iceoryx2's file names and unix socket paths.
    static MADE: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let pid = std::process::id() & 0xff_ffff;
    let n = MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed) & 0xff;
    let t = (crate::time::monotonic_ns() >> 10) as u32 & 0xff;
    format!("sw{pid:06x}{n:02x}{t:02x}_")
}

/// How many ids `create` tries before it gives up: each taken one was left by a dead
/// run whose pid came back, or is being made by another.
const ID_ATTEMPTS: usize = 64;

impl RunSpec {
    /// A fresh identity for a run in `run_dir`, owned by this process; writes `run.json`.
    pub fn create(run_dir: &Path, overrides: Overrides) -> io::Result<RunSpec> {
        let (prefix, root) = Self::make_root(run_dir)?;
        let spec = RunSpec {
            prefix,
            root,
            run_dir: run_dir.to_path_buf(),
            owner_pid: std::process::id(),
            overrides,
        };
        // Nothing of the run is left in shared memory if its run directory takes no
        // run.json (a full disk, say).
        if let Err(e) = crate::report::write_json(&run_dir.join(RUN_FILE), &spec) {
            spec.remove_shared_memory();
            return Err(e);
        }
        Ok(spec)
    }

    /// Makes the run's root directory under a fresh id: (prefix, root).
    ///
    /// The root appears with its owner file already in it (made under a staging name,
    /// then renamed), so that another run's `clear_stale_runs` never takes it for the
    /// leftover of a dead run. The staging directory is made exclusively and the
    /// owner file appears whole: a staging name or root that exists already is
    /// another's, and the next id is tried.
    fn make_root(run_dir: &Path) -> io::Result<(String, PathBuf)> {
        let named = |path: &Path| {
            let path = path.to_path_buf();
            move |e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", path.display()))
        };
        let mut last = None;
        for _ in 0..ID_ATTEMPTS {
            let prefix = unique_prefix();
            let id = prefix.trim_end_matches('_');
            let root = Path::new(RUNS_ROOT).join(format!("{ROOT_PREFIX}{id}"));
            let staging = Path::new(RUNS_ROOT).join(format!("{STAGING_PREFIX}{id}"));
            if root.exists() {
                continue;
            }
            match std::fs::create_dir(&staging) {
                Ok(()) => {}
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(named(&staging)(e)),
            }
            let made = (|| {
                let owner = staging.join("owner");
                crate::report::write_atomic(&owner, owner_stamp(std::process::id()).as_bytes())?;
                // Where the run lives, so that `supervisor status` finds it from anywhere.
                let dir = staging.join("run_dir");
                std::fs::write(&dir, run_dir.as_os_str().as_encoded_bytes())
                    .map_err(named(&dir))?;
                // Refuses to replace a root that appeared meanwhile (a non-empty one
                // cannot be replaced anyway): `renameat2(RENAME_NOREPLACE)`.
                rename_no_replace(&staging, &root).map_err(named(&root))
            })();
            match made {
                Ok(()) => return Ok((prefix, root)),
                Err(e) => {
                    let _ = std::fs::remove_dir_all(&staging);
                    if e.kind() != io::ErrorKind::AlreadyExists {
                        return Err(e);
                    }
                    last = Some(e);
                }
            }
        }
        Err(last.unwrap_or_else(|| {
            io::Error::new(
                io::ErrorKind::AlreadyExists,
                format!("no free run id in {RUNS_ROOT} after {ID_ATTEMPTS} tries"),
            )
        }))
    }

    /// The identity of the run in `run_dir`.
    pub fn load(run_dir: &Path) -> io::Result<RunSpec> {
        let path = run_dir.join(RUN_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            io::Error::new(
                e.kind(),
                format!("{}: {e} (is this a run directory?)", path.display()),
            )
        })?;
        serde_json::from_str(&text).map_err(|e| {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{}: {e}", path.display()),
            )
        })
    }

    /// The run's topology: the copy in the run directory with the overrides applied.
    pub fn topology(&self) -> Result<crate::topology::Topology, crate::topology::TopologyError> {
        let mut topo = crate::topology::load(&self.run_dir.join(TOPOLOGY_FILE))?;
        self.overrides.apply(&mut topo);
        Ok(topo)
    }

    /// The iceoryx2 configuration of this run: its prefix and root path.
    pub fn iceoryx_config(&self) -> Result<iceoryx2::config::Config, String> {
        use iceoryx2::prelude::{FileName, Path as IoxPath, SemanticString};
        let mut config = iceoryx2::config::Config::default();
        // The supervisor removes a dead process's remains before it starts the
        // replacement; every open scanning each service's nodes for the dead again
        // would cost a restarted agent most of its start-up.
        config.global.service.cleanup_dead_nodes_on_open = false;
        config.global.node.cleanup_dead_nodes_on_creation = false;
        // A service another process is creating is waited for this long. iceoryx2's
        // 1 s is too short on a loaded host: with every process of a run opening the
        // same services at its start on two busy cores, an agent gave up with
        // `PublishSubscribeOpenError(DoesNotExist)` while the world was still
        // creating its command channel.
        config.global.creation_timeout = CREATION_TIMEOUT;
        config.global.prefix = FileName::new(self.prefix.as_bytes())
            .map_err(|e| format!("run prefix {:?}: {e:?}", self.prefix))?;
        let mut root = self.root.to_string_lossy().into_owned();
        if !root.ends_with('/') {
            root.push('/');
        }
        let root =
            IoxPath::new(root.as_bytes()).map_err(|e| format!("run root {root:?}: {e:?}"))?;
        config.global.set_root_path(&root);
        Ok(config)
    }

    /// Every shared-memory file of this run that exists now.
    pub fn shared_memory_files(&self) -> Vec<PathBuf> {
        files_with_prefix(&self.prefix)
    }

    /// Makes every shared-memory file of the run readable and writable by its owner
    /// alone. iceoryx2 creates one, the node counter of the run's domain
    /// (`…_node.<version>.global_mgmt`), open to every user whatever its
    /// configuration says; every process of a run is one user's. Returns how many
    /// files it changed.
    pub fn restrict_shared_memory(&self) -> io::Result<usize> {
        use std::os::unix::fs::PermissionsExt;
        let mut changed = 0;
        for f in self.shared_memory_files() {
            let Ok(meta) = std::fs::metadata(&f) else {
                continue;
            };
            if meta.permissions().mode() & 0o077 != 0 {
                std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600))
                    .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", f.display())))?;
                changed += 1;
            }
        }
        Ok(changed)
    }

    /// Removes the run's shared memory and root directory. Only call this when no
    /// process of the run is alive. Returns how many files were removed.
    pub fn remove_shared_memory(&self) -> usize {
        let mut removed = 0;
        for f in self.shared_memory_files() {
            if std::fs::remove_file(&f).is_ok() {
                removed += 1;
            }
        }
        if self.root.starts_with(RUNS_ROOT) && std::fs::remove_dir_all(&self.root).is_ok() {
            removed += 1;
        }
        removed
    }
}

fn files_with_prefix(prefix: &str) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(SHM_DIR) else {
        return Vec::new();
    };
    dir.filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
        .map(|e| e.path())
        .collect()
}

/// `rename(2)` that fails with `AlreadyExists` rather than replace `to`.
fn rename_no_replace(from: &Path, to: &Path) -> io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        std::ffi::CString::new(p.as_os_str().as_bytes())
            .map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e))
    };
    let (from, to) = (c(from)?, c(to)?);
    // SAFETY: both are valid NUL-terminated paths; AT_FDCWD resolves them as given.
    let rc = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            from.as_ptr(),
            libc::AT_FDCWD,
            to.as_ptr(),
            libc::RENAME_NOREPLACE,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// `pid starttime`: the start time tells a live owner from a reused pid.
fn owner_stamp(pid: u32) -> String {
    format!("{pid} {}", process_start_time(pid).unwrap_or(0))
}

fn process_start_time(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name may hold spaces; fields resume after the last ')'.
    let rest = &stat[stat.rfind(')')? + 2..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

fn owner_alive(stamp: &str) -> bool {
    let mut it = stamp.split_whitespace();
    let (Some(pid), Some(start)) = (it.next(), it.next()) else {
        return false;
    };
    let (Ok(pid), Ok(start)) = (pid.parse::<u32>(), start.parse::<u64>()) else {
        return false;
    };
    process_start_time(pid) == Some(start)
}

/// A process's exit: 0, or 1 with the error and its causes on stderr, named by process.
/// A process whose opening of a channel was cut short by a termination request
/// ([`ChannelError::stopping`](crate::channel::ChannelError)) left as asked: 0.
pub fn exit_code<E>(process: &str, result: Result<(), E>) -> std::process::ExitCode
where
    E: std::fmt::Display + AsRef<dyn std::error::Error>,
{
    let stopping = |e: &E| {
        let mut cause: Option<&dyn std::error::Error> = Some(e.as_ref());
        while let Some(c) = cause {
            if c.downcast_ref::<crate::channel::ChannelError>()
                .is_some_and(|c| c.stopping)
            {
                return true;
            }
            cause = c.source();
        }
        false
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if stopping(&e) => {
            eprintln!("{process}: asked to stop while starting: {e:#}");
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{process}: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// A run whose supervisor is alive.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveRun {
    pub run_dir: PathBuf,
    pub owner_pid: u32,
}

/// Every run on this machine whose supervisor is alive, oldest owner first.
pub fn live_runs() -> Vec<LiveRun> {
    let mut runs = Vec::new();
    for (root, _, staging) in run_roots() {
        if staging {
            continue;
        }
        let stamp = std::fs::read_to_string(root.join("owner")).unwrap_or_default();
        if !owner_alive(&stamp) {
            continue;
        }
        let Ok(run_dir) = std::fs::read(root.join("run_dir")) else {
            continue;
        };
        let run_dir = PathBuf::from(String::from_utf8_lossy(&run_dir).into_owned());
        let owner_pid = stamp
            .split_whitespace()
            .next()
            .and_then(|p| p.parse().ok())
            .unwrap_or(0);
        runs.push(LiveRun { run_dir, owner_pid });
    }
    runs.sort_by_key(|r| r.owner_pid);
    runs
}

/// One process of a run holds its name: `world`, `camera` or `agent-3` runs at most
/// once per run, whoever started it (the supervisor, or a user in a terminal). An
/// advisory `flock` on `<run>/locks/<name>.lock`, which the kernel drops when the
/// holder dies, however it dies; the file holds the holder's pid.
pub struct ProcessLock {
    _file: std::fs::File,
}

/// Exit code of a process that found its name already held.
pub const EXIT_ALREADY_RUNNING: u8 = 3;

impl ProcessLock {
    fn path(run_dir: &Path, name: &str) -> PathBuf {
        run_dir.join("locks").join(format!("{name}.lock"))
    }

    fn open(run_dir: &Path, name: &str) -> io::Result<std::fs::File> {
        let path = Self::path(run_dir, name);
        std::fs::create_dir_all(path.parent().expect("a locks directory"))?;
        std::fs::File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
    }

    fn try_lock(file: &std::fs::File) -> bool {
        use std::os::fd::AsRawFd;
        // SAFETY: flock(2) on a file descriptor we own.
        unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) == 0 }
    }

    /// Takes the name for this process; `Err` with the holder's pid if it is taken.
    pub fn acquire(run_dir: &Path, name: &str) -> io::Result<Result<ProcessLock, u32>> {
        use std::io::{Seek, Write};
        let mut file = Self::open(run_dir, name)?;
        if !Self::try_lock(&file) {
            return Ok(Err(Self::read_pid(&file)));
        }
        file.set_len(0)?;
        file.seek(io::SeekFrom::Start(0))?;
        write!(file, "{}", std::process::id())?;
        Ok(Ok(ProcessLock { _file: file }))
    }

    /// The pid of the live process that holds `name`, if one does.
    pub fn holder(run_dir: &Path, name: &str) -> Option<u32> {
        let file = Self::open(run_dir, name).ok()?;
        if Self::try_lock(&file) {
            // Free: dropping the file releases the lock we just took.
            return None;
        }
        Some(Self::read_pid(&file))
    }

    fn read_pid(file: &std::fs::File) -> u32 {
        use std::io::Read;
        let mut text = String::new();
        let _ = (&*file).read_to_string(&mut text);
        text.trim().parse().unwrap_or(0)
    }
}

/// Takes `name` for this process, or ends it with [`EXIT_ALREADY_RUNNING`] and a
/// message naming the holder.
pub fn lock_or_exit(run_dir: &Path, name: &str) -> io::Result<ProcessLock> {
    match ProcessLock::acquire(run_dir, name)? {
        Ok(lock) => Ok(lock),
        Err(pid) => {
            eprintln!("{name}: already running in this run (pid {pid}); not starting a second one");
            std::process::exit(i32::from(EXIT_ALREADY_RUNNING));
        }
    }
}

/// Removes the shared memory and root directories of runs whose owner is dead.
/// Returns the prefixes cleared.
pub fn clear_stale_runs() -> Vec<String> {
    let mut cleared = Vec::new();
    for (root, id, staging) in run_roots() {
        let stamp = std::fs::read_to_string(root.join("owner")).unwrap_or_default();
        // A root being made has no owner file for a moment: not stale, unless its
        // maker died before it wrote one.
        if owner_alive(&stamp) || (staging && stamp.is_empty() && !abandoned(&root)) {
            continue;
        }
        let prefix = format!("{id}_");
        for f in files_with_prefix(&prefix) {
            let _ = std::fs::remove_file(f);
        }
        let _ = std::fs::remove_dir_all(&root);
        cleared.push(prefix);
    }
    cleared
}

/// How long a root being made may go without its owner file before it is taken for the
/// leftover of a maker that died: making it takes microseconds.
const STAGING_GRACE: std::time::Duration = std::time::Duration::from_secs(60);

fn abandoned(staging: &Path) -> bool {
    std::fs::metadata(staging)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age > STAGING_GRACE)
}

/// Every run root (and root being made) in [`RUNS_ROOT`]: (path, run id, staging).
fn run_roots() -> Vec<(PathBuf, String, bool)> {
    let Ok(dir) = std::fs::read_dir(RUNS_ROOT) else {
        return Vec::new();
    };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            if let Some(id) = name.strip_prefix(ROOT_PREFIX) {
                Some((e.path(), id.to_string(), false))
            } else {
                name.strip_prefix(STAGING_PREFIX)
                    .map(|id| (e.path(), id.to_string(), true))
            }
        })
        .filter(|(p, _, _)| p.is_dir())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_process_is_alive_and_a_made_up_one_is_not() {
        assert!(owner_alive(&owner_stamp(std::process::id())));
        assert!(!owner_alive("4000000000 1"));
        assert!(!owner_alive("garbage"));
    }

    #[test]
    fn a_process_name_is_held_once_and_freed_with_its_holder() {
        let dir = std::env::temp_dir().join(format!("swarm-lock-{}", std::process::id()));
        let first = ProcessLock::acquire(&dir, "agent-3").unwrap().unwrap();
        assert_eq!(
            ProcessLock::holder(&dir, "agent-3"),
            Some(std::process::id())
        );
        // A second open file description conflicts with the first, even in-process.
        assert_eq!(
            ProcessLock::acquire(&dir, "agent-3").unwrap().err(),
            Some(std::process::id())
        );
        assert_eq!(ProcessLock::holder(&dir, "agent-4"), None);
        drop(first);
        assert_eq!(ProcessLock::holder(&dir, "agent-3"), None);
        assert!(ProcessLock::acquire(&dir, "agent-3").unwrap().is_ok());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn prefixes_differ_between_calls() {
        // Back to back, in one process: the counter tells them apart.
        let a = unique_prefix();
        let b = unique_prefix();
        assert_ne!(a, b);
        assert!(a.starts_with("sw") && a.ends_with('_'));
        assert_eq!(a.len(), "sw".len() + 10 + 1);
    }

    #[test]
    fn a_rename_never_replaces_what_is_there() {
        let dir = std::env::temp_dir().join(format!("swarm-noreplace-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (from, to) = (dir.join("from"), dir.join("to"));
        std::fs::create_dir_all(&from).unwrap();
        // An empty directory is what a plain rename(2) would silently replace.
        std::fs::create_dir_all(&to).unwrap();
        let e = rename_no_replace(&from, &to).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::AlreadyExists, "{e}");
        assert!(from.exists());
        std::fs::remove_dir(&to).unwrap();
        rename_no_replace(&from, &to).unwrap();
        assert!(to.exists() && !from.exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn runs_made_at_once_by_many_threads_each_get_their_own_root() {
        let dir = std::env::temp_dir().join(format!("swarm-many-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let specs: Vec<RunSpec> = std::thread::scope(|s| {
            let makers: Vec<_> = (0..8)
                .map(|t| {
                    let d = dir.join(t.to_string());
                    std::fs::create_dir_all(&d).unwrap();
                    s.spawn(move || {
                        (0..20)
                            .map(|_| RunSpec::create(&d, Overrides::default()).unwrap())
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            // Another run clearing stale roots meanwhile takes none of them.
            let cleaner = s.spawn(|| {
                for _ in 0..200 {
                    clear_stale_runs();
                }
            });
            let all = makers.into_iter().flat_map(|m| m.join().unwrap()).collect();
            cleaner.join().unwrap();
            all
        });
        let mut roots: Vec<&PathBuf> = specs.iter().map(|s| &s.root).collect();
        roots.sort();
        roots.dedup();
        assert_eq!(roots.len(), 160);
        for s in &specs {
            assert!(s.root.join("owner").exists(), "{}", s.root.display());
            assert_eq!(s.remove_shared_memory(), 1);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
