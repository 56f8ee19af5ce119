//! The channel layer against real iceoryx2 shared memory, in one process with two nodes.

use std::time::Duration;
use swarm::channel::{wait, Bus, Capacity, Wake};
use swarm::msg::{Detection, FrameHeader, Header, PoseMsg};
use swarm::run::RunSpec;

fn temp_run_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("swarm-test-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn messages_and_slices_cross_and_the_run_leaves_no_shared_memory() {
    let dir = temp_run_dir("channel");
    let run = RunSpec::create(&dir, Default::default()).unwrap();
    let cap = Capacity::for_robots(4);
    {
        let a = Bus::open(&run, "agent-1", cap).unwrap();
        let b = Bus::open(&run, "agent-2", cap).unwrap();
        let pose_pub = a.publisher_with::<PoseMsg>("robot/1/pose", true).unwrap();
        let pose_sub = b.subscriber_with::<PoseMsg>("robot/1/pose", true).unwrap();
        let frame_pub = a
            .slice_publisher_with::<Detection, FrameHeader>("camera/frame", 8, true)
            .unwrap();
        let frame_sub = b
            .slice_subscriber_with::<Detection, FrameHeader>("camera/frame", true)
            .unwrap();

        let ws = b.waitset().unwrap();
        let _g = pose_sub.attach(&ws).unwrap();

        pose_pub
            .send(PoseMsg {
                header: Header::new(7, 1_000, 1),
                x_m: 1.5,
                y_m: -2.0,
                heading_rad: 0.25,
                since_fix_s: 0.0,
                ..Default::default()
            })
            .unwrap();
        assert_eq!(wait(&ws, Duration::from_secs(5)).unwrap(), Wake::Ready);
        let got = pose_sub.latest().unwrap().expect("a pose");
        assert_eq!(got.header.seq, 7);
        assert_eq!((got.x_m, got.y_m, got.heading_rad), (1.5, -2.0, 0.25));

        let header = FrameHeader {
            header: Header::new(3, 0, 9),
            dropouts: 2,
            ..Default::default()
        };
        frame_pub
            .send_with(header, 5, |i| Detection {
                id: i as u32 + 10,
                confidence: 1.0,
                x_m: i as f64,
                y_m: 0.0,
                heading_rad: 0.0,
            })
            .unwrap();
        let mut seen = Vec::new();
        frame_sub
            .for_each(|h, d| {
                assert_eq!(h.dropouts, 2);
                seen.extend(d.iter().map(|x| x.id));
            })
            .unwrap();
        assert_eq!(seen, vec![10, 11, 12, 13, 14]);
        assert!(
            !run.shared_memory_files().is_empty(),
            "the run uses /dev/shm"
        );
    }
    run.remove_shared_memory();
    assert!(
        run.shared_memory_files().is_empty(),
        "left behind: {:?}",
        run.shared_memory_files()
    );
    assert!(!run.root.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn overwritten_messages_are_counted_as_lost_and_history_is_not_a_delay() {
    use swarm::latency::{decode_histogram, snapshot};
    let dir = temp_run_dir("losses");
    let run = RunSpec::create(&dir, Default::default()).unwrap();
    let cap = Capacity::for_robots(4);
    {
        let a = Bus::open(&run, "agent-5", cap).unwrap();
        let b = Bus::open(&run, "agent-6", cap).unwrap();
        let publisher = a.publisher_with::<PoseMsg>("robot/5/pose", false).unwrap();
        let sub = b.subscriber_with::<PoseMsg>("robot/5/pose", false).unwrap();
        let pose = |k| PoseMsg {
            header: Header::new(k, 0, 5),
            ..Default::default()
        };
        publisher.send(pose(0)).unwrap();
        assert_eq!(sub.latest().unwrap().map(|p| p.header.count), Some(1));
        // 40 more before the subscriber looks again: its buffer keeps the newest, the
        // rest are overwritten (safe overflow) and show as a gap in the counter.
        for k in 1..=40 {
            publisher.send(pose(k)).unwrap();
        }
        let mut seen = Vec::new();
        sub.for_each(|p| seen.push(p.header.count)).unwrap();
        assert_eq!(seen.len(), cap.buffer);
        assert_eq!(*seen.last().unwrap(), 41);
        // A subscriber that joins now finds the newest as history.
        let late = b.subscriber_with::<PoseMsg>("robot/5/pose", false).unwrap();
        publisher.update_connections().unwrap();
        assert_eq!(late.latest().unwrap().map(|p| p.header.count), Some(41));

        let s = snapshot();
        let pairs: Vec<_> = s
            .pairs
            .iter()
            .filter(|p| p.channel == "robot/5/pose" && p.publisher == "agent-5")
            .collect();
        let received: u64 = pairs.iter().map(|p| p.received).sum();
        let lost: u64 = pairs.iter().map(|p| p.lost).sum();
        let history: u64 = pairs.iter().map(|p| p.history).sum();
        let delays: u64 = pairs
            .iter()
            .map(|p| decode_histogram(&p.histogram).unwrap().len())
            .sum();
        assert_eq!(
            (received, lost, history, delays),
            (
                1 + cap.buffer as u64 + 1,
                40 - cap.buffer as u64,
                1,
                1 + cap.buffer as u64
            )
        );
        assert!(s
            .sent
            .iter()
            .any(|c| c.channel == "robot/5/pose" && c.sent == 41));
    }
    run.remove_shared_memory();
    let _ = std::fs::remove_dir_all(&dir);
}
