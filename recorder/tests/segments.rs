//! Segments on real files: written and read back, cut short as a killed recorder
//! leaves them, and files that are not recordings.

use recorder::encode::{decode, encode};
use recorder::read::{read_bytes, read_run, read_segment, segment_paths};
use recorder::segment::{file_name, Segment};
use recorder::RecordError;
use std::path::PathBuf;
use std::time::Duration;
use swarm::msg::{Header, PoseMsg};

/// A fresh directory of this test's own, removed at the end.
struct Dir(PathBuf);

impl Dir {
    fn new(test: &str) -> Dir {
        let d = std::env::temp_dir().join(format!("recorder-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Dir(d)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn pose(seq: u64) -> PoseMsg {
    PoseMsg {
        header: Header::new(seq, seq * 15_000_000, 3),
        x_m: 0.25 * seq as f64,
        y_m: -1.0,
        heading_rad: 0.5,
        since_fix_s: f64::INFINITY,
        valid: 1,
        reserved: 0,
    }
}

/// Writes `n` poses on `robot/3/pose`, sequence = step, log time 1 ms apart, a
/// chunk closed whenever it is due (as the recorder looks after each round).
fn write_poses(s: &mut Segment, from: u64, n: u64) {
    let id = s.channel_of::<PoseMsg>("robot/3/pose").unwrap();
    for k in from..from + n {
        let p = pose(k);
        s.write(
            id,
            k as u32,
            k * 1_000_000,
            p.header.sim_time_ns,
            &encode(&p),
        )
        .unwrap();
        s.flush_if_due().unwrap();
    }
}

#[test]
fn a_chunk_is_closed_once_it_holds_its_size() {
    let dir = Dir::new("size");
    let path = dir.0.join(file_name(1));
    // A period that never passes here: only the size closes chunks.
    let mut s = Segment::create(&path, 2_000, Duration::from_secs(3600)).unwrap();
    write_poses(&mut s, 0, 300);
    assert!(!s.chunk_full(), "just closed, or not full yet");
    std::mem::forget(s);
    let on_disk = read_segment(&path).unwrap().messages.len();
    // A pose record is about 90 bytes: at most one chunk's worth is still open.
    assert!(
        (300 - 2_000 / 60..300).contains(&on_disk),
        "{on_disk} of 300 on disk"
    );
}

#[test]
fn a_finished_segment_reads_back_every_message_as_it_was_sent() {
    let dir = Dir::new("finished");
    let path = dir.0.join(file_name(1));
    let mut s = Segment::create(&path, 64 * 1024, Duration::from_secs(1)).unwrap();
    write_poses(&mut s, 0, 500);
    s.attach("topology.toml", "application/toml", b"name = \"x\"\n")
        .unwrap();
    let bytes = s.finish().unwrap();
    assert!(bytes > 500 * 40, "{bytes} bytes");
    let r = read_segment(&path).unwrap();
    assert!(!r.truncated);
    assert_eq!(r.messages.len(), 500);
    for (k, m) in r.messages.iter().enumerate() {
        assert_eq!(
            (m.topic.as_str(), m.schema.as_str()),
            ("robot/3/pose", "swarm::PoseMsg/2")
        );
        assert_eq!(m.encoding, "bincode");
        assert_eq!(m.sequence, k as u32);
        assert_eq!(m.log_time_ns, k as u64 * 1_000_000);
        assert_eq!(decode::<PoseMsg>(m).unwrap(), pose(k as u64));
    }
}

#[test]
fn a_killed_recorder_leaves_everything_up_to_its_last_closed_chunk() {
    let dir = Dir::new("killed");
    let path = dir.0.join(file_name(1));
    // Chunks larger than everything written: only `flush` closes one.
    let mut s = Segment::create(&path, 1 << 30, Duration::from_secs(3600)).unwrap();
    write_poses(&mut s, 0, 100);
    s.flush().unwrap();
    write_poses(&mut s, 100, 50);
    // The process dies here: no footer, the open chunk never written.
    std::mem::forget(s);
    let r = read_segment(&path).unwrap();
    assert!(r.truncated, "no footer");
    assert_eq!(r.messages.len(), 100);
    assert_eq!(r.messages.last().unwrap().sequence, 99);
}

#[test]
fn a_chunk_is_closed_once_its_period_has_passed() {
    let dir = Dir::new("period");
    let path = dir.0.join(file_name(1));
    let mut s = Segment::create(&path, 1 << 30, Duration::from_millis(50)).unwrap();
    write_poses(&mut s, 0, 10);
    std::thread::sleep(Duration::from_millis(60));
    // Due now: the recorder's next round's `flush_if_due` closes the chunk.
    s.flush_if_due().unwrap();
    std::mem::forget(s);
    assert_eq!(read_segment(&path).unwrap().messages.len(), 10);
}

#[test]
fn a_file_cut_anywhere_reads_without_a_panic() {
    let dir = Dir::new("cut");
    let path = dir.0.join(file_name(1));
    let mut s = Segment::create(&path, 2_000, Duration::from_secs(1)).unwrap();
    write_poses(&mut s, 0, 200);
    s.finish().unwrap();
    let whole = std::fs::read(&path).unwrap();
    let mut last = 0;
    for cut in (0..whole.len()).step_by(97) {
        match read_bytes(&path, &whole[..cut]) {
            Ok(r) => {
                // Never more than was written, never out of order.
                assert!(r.messages.len() <= 200);
                assert!(r.messages.len() >= last, "a longer prefix reads no less");
                last = r.messages.len();
                for (k, m) in r.messages.iter().enumerate() {
                    assert_eq!(m.sequence, k as u32);
                }
            }
            Err(e) => assert!(cut < 16, "cut at {cut}: {e}"),
        }
    }
    assert!(
        last > 150,
        "most of the file read back from its prefixes: {last}"
    );
}

#[test]
fn a_foreign_file_and_a_missing_recording_are_clear_errors() {
    let dir = Dir::new("foreign");
    let path = dir.0.join(file_name(1));
    std::fs::write(&path, b"name = \"not a recording\"\n").unwrap();
    let e = read_segment(&path).unwrap_err();
    assert!(matches!(e, RecordError::NotMcap(..)), "{e}");
    assert!(
        e.to_string().contains("recording.mcap is not an MCAP file"),
        "{e}"
    );
    std::fs::remove_file(&path).unwrap();
    let e = read_run(&dir.0).unwrap_err();
    assert!(e.to_string().contains("has no recording"), "{e}");
}

#[test]
fn segments_are_read_in_order_up_to_the_first_missing_number() {
    let dir = Dir::new("order");
    for n in [1, 2, 3, 5] {
        let mut s =
            Segment::create(&dir.0.join(file_name(n)), 1 << 16, Duration::from_secs(1)).unwrap();
        write_poses(&mut s, u64::from(n) * 10, 2);
        s.finish().unwrap();
    }
    let names: Vec<String> = segment_paths(&dir.0)
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["recording.mcap", "recording.2.mcap", "recording.3.mcap"]
    );
    let run = read_run(&dir.0).unwrap();
    let firsts: Vec<u32> = run.iter().map(|s| s.messages[0].sequence).collect();
    assert_eq!(firsts, [10, 20, 30]);
    // A segment never overwrites another.
    assert!(Segment::create(&dir.0.join(file_name(2)), 1 << 16, Duration::from_secs(1)).is_err());
}

#[test]
fn a_message_of_another_type_or_version_is_refused_by_name() {
    let dir = Dir::new("schema");
    let path = dir.0.join(file_name(1));
    let mut s = Segment::create(&path, 1 << 16, Duration::from_secs(1)).unwrap();
    write_poses(&mut s, 0, 1);
    s.finish().unwrap();
    let mut m = read_segment(&path).unwrap().messages.remove(0);
    let e = decode::<swarm::msg::WheelCmd>(&m).unwrap_err();
    assert!(e.to_string().contains("expected swarm::WheelCmd/2"), "{e}");
    m.data.push(0);
    let e = decode::<PoseMsg>(&m).unwrap_err();
    assert!(e.to_string().contains("1 bytes left over"), "{e}");
    m.data.truncate(3);
    assert!(decode::<PoseMsg>(&m).is_err());
}
