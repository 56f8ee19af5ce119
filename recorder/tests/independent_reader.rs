//! The recorder's segments as another implementation reads them: the `mcap` package
//! from PyPI (`read_mcap.py`), in a virtual environment this test makes once under
//! the target directory. Nothing is skipped: without Python or PyPI the test fails.

use recorder::encode::encode;
use recorder::segment::{file_name, Segment};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Duration;
use swarm::msg::{Goal, GoalSource, Header, PoseMsg};

fn read(path: &Path) -> Value {
    e2e::mcap_py::read(Path::new(env!("CARGO_TARGET_TMPDIR")), path)
}

fn dir(test: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("independent-{test}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(s: &mut Segment, poses: std::ops::Range<u64>) {
    let pose = s.channel_of::<PoseMsg>("robot/3/pose").unwrap();
    let goal = s.channel_of::<Goal>("driver/goal").unwrap();
    for k in poses {
        let p = PoseMsg {
            header: Header::new(k, k * 15_000_000, 3),
            ..Default::default()
        };
        s.write(pose, k as u32, k * 1_000, 0, &encode(&p)).unwrap();
        if k % 10 == 0 {
            let g = Goal::new(
                Header::new(k, 0, swarm::msg::SENDER_SUPERVISOR),
                GoalSource::Supervisor,
            );
            s.write(goal, (k / 10) as u32, k * 1_000, 0, &encode(&g))
                .unwrap();
        }
    }
}

#[test]
fn another_reader_finds_every_message_its_schema_and_the_attachment() {
    let d = dir("finished");
    let path = d.join(file_name(1));
    let mut s = Segment::create(&path, 4_096, Duration::from_secs(1)).unwrap();
    s.attach("topology.toml", "application/toml", b"name = \"x\"\n")
        .unwrap();
    write(&mut s, 0..300);
    s.finish().unwrap();
    let r = read(&path);
    assert_eq!(r["messages"]["robot/3/pose"], 300, "{r}");
    assert_eq!(r["messages"]["driver/goal"], 30, "{r}");
    assert_eq!(r["schemas"]["robot/3/pose"], "swarm::PoseMsg/2");
    assert_eq!(r["schemas"]["driver/goal"], "swarm::Goal/2");
    assert_eq!(r["encodings"]["robot/3/pose"], "bincode");
    let seq: Vec<u64> = r["sequences"]["robot/3/pose"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(seq, (0..300).collect::<Vec<_>>());
    assert_eq!(r["attachments"][0], "topology.toml");
    assert_eq!(r["truncated"], false);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn another_reader_opens_what_a_killed_recorder_flushed() {
    let d = dir("killed");
    let path = d.join(file_name(1));
    let mut s = Segment::create(&path, 1 << 30, Duration::from_secs(3600)).unwrap();
    write(&mut s, 0..120);
    s.flush().unwrap();
    write(&mut s, 120..150);
    std::mem::forget(s);
    let r = read(&path);
    assert_eq!(r["messages"]["robot/3/pose"], 120, "{r}");
    assert_eq!(r["messages"]["driver/goal"], 12, "{r}");
    assert_eq!(r["truncated"], true);
    let _ = std::fs::remove_dir_all(&d);
}
