//! The `recording` tool (`supervisor info`, `supervisor plot`) on recordings made
//! here with the recorder's own writer: what it prints, what it draws, and a clear
//! error for what is no recording.

use recorder::encode::{encode, schema_of_slice, SliceMsg};
use recorder::segment::{Encoding, Segment};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;
use swarm::msg::{Header, PoseMsg, RobotTruth, WorldStateHeader};

fn tool(args: &[&Path]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_recording"))
        .args(args)
        .output()
        .expect("the recording tool runs")
}

fn dir(test: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("tool-{test}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn topology_text() -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../topologies/thesis-circles.toml"))
        .unwrap()
}

/// A run directory holding one finished segment: the topology attached and `steps`
/// world states of every robot moving right, each robot's estimate 1 cm off.
fn recorded(dir: &Path, steps: u64) -> PathBuf {
    let topo = swarm::topology::load_str(
        std::str::from_utf8(&topology_text()).unwrap(),
        "thesis-circles.toml",
    )
    .unwrap();
    let path = dir.join("recording.mcap");
    let mut s = Segment::create(&path, 64 * 1024, Duration::from_secs(1)).unwrap();
    s.attach("topology.toml", "application/toml", &topology_text())
        .unwrap();
    let state = s
        .channel(
            "world/state",
            &schema_of_slice::<RobotTruth, WorldStateHeader>(),
            Encoding::Bincode,
            &[],
        )
        .unwrap();
    for k in 0..steps {
        let t_ns = k * 100_000_000;
        let records: Vec<RobotTruth> = topo
            .robots
            .iter()
            .map(|r| RobotTruth {
                id: r.id,
                x_m: r.start.x + 0.01 * k as f64,
                y_m: r.start.y,
                ..Default::default()
            })
            .collect();
        let m = SliceMsg {
            header: WorldStateHeader {
                header: Header::new(k, t_ns, swarm::msg::SENDER_WORLD),
                ..Default::default()
            },
            records: records.clone(),
        };
        s.write(state, k as u32 + 1, k, t_ns, &encode(&m)).unwrap();
        for r in &records {
            let topic = format!("robot/{}/pose", r.id);
            let id = s.channel_of::<PoseMsg>(&topic).unwrap();
            let p = PoseMsg {
                header: Header::new(k, t_ns, r.id),
                x_m: r.x_m + 0.01,
                y_m: r.y_m,
                valid: 1,
                ..Default::default()
            };
            s.write(id, k as u32 + 1, k, t_ns, &encode(&p)).unwrap();
        }
    }
    s.finish().unwrap();
    path
}

#[test]
fn info_names_the_run_its_segments_and_every_channel_with_its_count() {
    let d = dir("info");
    recorded(&d, 30);
    let out = tool(&[Path::new("info"), &d]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("run:       thesis-circles (seed"), "{text}");
    assert!(text.contains("messages:  150"), "{text}");
    assert!(text.contains("simulated: 0.000 s to 2.900 s"), "{text}");
    let state = text
        .lines()
        .find(|l| l.trim_start().starts_with("world/state"))
        .unwrap_or_else(|| panic!("a world/state line: {text}"));
    assert!(state.contains(" 30 msgs"), "{state}");
    assert!(state.contains("swarm::WorldStateHeader/"), "{state}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn plot_draws_every_picture_of_a_recording_into_the_run_directory() {
    let d = dir("plot");
    recorded(&d, 40);
    let out = tool(&[Path::new("plot"), &d]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for name in [
        "paths.png",
        "panels.png",
        "distance.png",
        "separation.png",
        "error.png",
    ] {
        let p = d.join("plots").join(name);
        assert!(text.contains(&p.display().to_string()), "{text}");
        let bytes = std::fs::read(&p).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{name}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn what_is_no_recording_is_a_clear_error_naming_it() {
    let d = dir("bad");
    let check = |path: &Path, words: &str| {
        for verb in ["info", "plot"] {
            let out = tool(&[Path::new(verb), path]);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{verb} {}: {err}",
                path.display()
            );
            assert!(err.starts_with("recording: error: "), "{err}");
            assert!(err.contains(words), "{verb}: {err}");
            assert!(!err.contains("panicked"), "{err}");
        }
    };
    check(&d, "has no recording (no recording.mcap in it)");
    check(&d.join("missing.mcap"), "No such file or directory");
    let foreign = d.join("foreign.mcap");
    std::fs::write(&foreign, b"PK\x03\x04 a zip, not a recording").unwrap();
    check(&foreign, "is not an MCAP file");
    // An MCAP file of something else: no topology, nothing the run can be told from.
    let other = d.join("other.mcap");
    Segment::create(&other, 1024, Duration::from_secs(1))
        .unwrap()
        .finish()
        .unwrap();
    let out = tool(&[Path::new("plot"), &other]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("has no topology attached"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_segment_cut_short_is_read_to_its_last_closed_chunk() {
    let d = dir("cut");
    let path = recorded(&d, 200);
    let bytes = std::fs::read(&path).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out = tool(&[Path::new("info"), &cut]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("cut short: read to its last closed chunk"),
        "{text}"
    );
    let out = tool(&[Path::new("plot"), &cut]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&d);
}
