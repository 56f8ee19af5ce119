//! `[ipc]`: the wake strategy and its budget, with the diagnostics of the rest of the
//! file (line, column, what is wrong); a file without the table gets the defaults.

use super::{parse, Ipc, Topology, TopologyError, WakeStrategy, DEFAULT_SPIN_BUDGET_S};

/// A valid file without `[ipc]` (it is appended at the end, from line 26 on).
const GOOD: &str = r#"name = "ipc"
units = "mm"
[time]
mode = "lockstep"
duration = 10
[field]
size = [2000, 2000]
[robot_model]
kind = "ideal"
[algorithm]
law = "scaled"
alpha = 200
beta = 0.5
[[robot]]
id = 1
start = [500, 500]
region = { circle = { center = [1500, 1500], radius = 200 } }
[[robot]]
id = 2
start = [1500, 500]
region = { box = { min = [0, 1000], max = [400, 2000] } }
[graph]
shape = "chain"
"#;

/// `GOOD` with an `[ipc]` table holding `body` (its first key on line 25).
fn with_ipc(body: &str) -> String {
    format!("{GOOD}[ipc]\n{body}\n")
}

fn ok(text: &str) -> Topology {
    parse(text, "t.toml").unwrap_or_else(|e| panic!("expected a good file, got:\n{e}"))
}

fn bad(text: &str) -> TopologyError {
    match parse(text, "t.toml") {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e,
    }
}

/// The file has exactly one error, whose headline is `headline`.
fn only(text: &str, headline: &str) {
    let e = bad(text);
    let lines: Vec<String> = e.diagnostics.iter().map(|d| d.headline()).collect();
    assert_eq!(lines, vec![headline.to_string()], "{e}");
}

#[test]
fn a_file_without_ipc_waits_in_the_waitset_and_measures() {
    let t = ok(GOOD);
    assert_eq!(t.ipc, Ipc::default());
    assert_eq!(t.ipc.wake, WakeStrategy::Waitset);
    assert!(t.ipc.measure);
    // An empty table is the same.
    assert_eq!(ok(&with_ipc("")).ipc, Ipc::default());
}

#[test]
fn each_strategy_is_read() {
    assert_eq!(
        ok(&with_ipc("wake = \"waitset\"")).ipc.wake,
        WakeStrategy::Waitset
    );
    assert_eq!(
        ok(&with_ipc("wake = \"spin\"")).ipc.wake,
        WakeStrategy::Spin
    );
    assert_eq!(
        ok(&with_ipc("wake = \"spin-then-wait\"")).ipc.wake,
        WakeStrategy::SpinThenWait {
            budget_s: DEFAULT_SPIN_BUDGET_S
        }
    );
    assert_eq!(DEFAULT_SPIN_BUDGET_S, 50e-6);
    assert_eq!(
        ok(&with_ipc("wake = \"spin-then-wait\"\nspin_budget_us = 200"))
            .ipc
            .wake,
        WakeStrategy::SpinThenWait { budget_s: 200e-6 }
    );
    // The longest budget is one second, in microseconds, as an integer or not.
    assert_eq!(
        ok(&with_ipc(
            "wake = \"spin-then-wait\"\nspin_budget_us = 1000000"
        ))
        .ipc
        .wake,
        WakeStrategy::SpinThenWait { budget_s: 1.0 }
    );
    assert_eq!(
        ok(&with_ipc("wake = \"spin-then-wait\"\nspin_budget_us = 0.5"))
            .ipc
            .wake,
        WakeStrategy::SpinThenWait { budget_s: 0.5e-6 }
    );
    let t = ok(&with_ipc("measure = false\nwake = \"spin\""));
    assert!(!t.ipc.measure);
    assert_eq!(t.ipc.wake, WakeStrategy::Spin);
}

#[test]
fn an_unknown_strategy_is_named_with_the_choices() {
    only(
        &with_ipc("wake = \"spin_then_wait\""),
        "t.toml:25:8: unknown wake strategy \"spin_then_wait\" (did you mean \"spin-then-wait\"?); expected \"waitset\", \"spin\" or \"spin-then-wait\"",
    );
    only(
        &with_ipc("wake = \"poll\""),
        "t.toml:25:8: unknown wake strategy \"poll\"; expected \"waitset\", \"spin\" or \"spin-then-wait\"",
    );
}

#[test]
fn a_budget_out_of_range_is_refused() {
    for value in ["0", "-5", "1000001", "nan", "inf"] {
        only(
            &with_ipc(&format!(
                "spin_budget_us = {value}\nwake = \"spin-then-wait\""
            )),
            &format!(
                "t.toml:25:18: ipc.spin_budget_us must be above 0 and at most 1000000 us (1 s), got {value} us"
            ),
        );
    }
}

#[test]
fn a_budget_without_spin_then_wait_is_an_error() {
    only(
        &with_ipc("wake = \"spin\"\nspin_budget_us = 50"),
        "t.toml:26:18: ipc.spin_budget_us applies only to wake = \"spin-then-wait\"; wake = \"spin\" polls until a message comes",
    );
    // Without `wake`, the default (waitset) has no budget either; a bad value is
    // reported once, as the budget that has no strategy to go with.
    only(
        &with_ipc("spin_budget_us = -1"),
        "t.toml:25:18: ipc.spin_budget_us applies only to wake = \"spin-then-wait\"; wake = \"waitset\" (the default) never spins",
    );
}

#[test]
fn unknown_keys_and_wrong_types_are_reported_at_their_place() {
    only(
        &with_ipc("wake = \"spin\"\nbudget_us = 5"),
        "t.toml:26:1: unknown key `budget_us` in [ipc]; expected `wake`, `spin_budget_us` or `measure`",
    );
    only(
        &with_ipc("mesure = true"),
        "t.toml:25:1: unknown key `mesure` in [ipc] (did you mean `measure`?)",
    );
    let e = bad(&with_ipc("measure = \"yes\""));
    assert_eq!(e.diagnostics.len(), 1, "{e}");
    let h = e.diagnostics[0].headline();
    assert!(h.starts_with("t.toml:25:11: ipc.measure must be"), "{h}");
    let e = bad(&with_ipc("wake = 3"));
    assert_eq!(e.diagnostics.len(), 1, "{e}");
    let h = e.diagnostics[0].headline();
    assert!(h.starts_with("t.toml:25:8: ipc.wake must be"), "{h}");
    // `ipc` not a table.
    let e = bad(&format!("{GOOD}ipc = \"spin\"\n"));
    assert_eq!(e.diagnostics.len(), 1, "{e}");
}

#[test]
fn ipc_errors_come_with_the_rest_of_the_files() {
    let text =
        with_ipc("wake = \"spin\"\nspin_budget_us = 50").replace("alpha = 200", "alpha = -1");
    let e = bad(&text);
    assert_eq!(e.diagnostics.len(), 2, "{e}");
    assert!(e.diagnostics[0].message.contains("alpha"), "{e}");
    assert!(e.diagnostics[1].message.contains("spin_budget_us"), "{e}");
}

/// `GOOD` with a `[record]` table holding `body` (its first key on line 25).
fn with_record(body: &str) -> String {
    format!("{GOOD}[record]\n{body}\n")
}

#[test]
fn a_file_without_record_is_recorded_whole_and_record_reads_its_keys() {
    use super::model::{Record, DEFAULT_CHUNK_BYTES};
    assert_eq!(ok(GOOD).record, Record::default());
    assert!(ok(GOOD).record.enabled);
    let r = ok(&with_record(
        "enabled = false\nexclude = [\"camera/frame\", \"robot/*/odometry\"]\nchunk_kib = 64",
    ))
    .record;
    assert!(!r.enabled);
    assert_eq!(r.chunk_bytes, 64 * 1024);
    assert!(!r.records("camera/frame") && !r.records("robot/7/odometry"));
    assert!(r.records("robot/7/pose") && r.records("world/state"));
    assert_eq!(ok(&with_record("")).record.chunk_bytes, DEFAULT_CHUNK_BYTES);
}

#[test]
fn record_refuses_a_channel_no_run_has_and_a_chunk_out_of_range_where_they_are() {
    let e = bad(&with_record("exclude = [\"camera/frames\"]"));
    let lines: Vec<String> = e.diagnostics.iter().map(|d| d.headline()).collect();
    assert_eq!(lines.len(), 1, "{e}");
    assert!(lines[0].starts_with("t.toml:25:12: "), "{e}");
    assert!(
        lines[0].contains("\"camera/frames\" names no channel"),
        "{e}"
    );
    for kib in ["0", "65537", "-3"] {
        let e = bad(&with_record(&format!("chunk_kib = {kib}")));
        let lines: Vec<String> = e.diagnostics.iter().map(|d| d.headline()).collect();
        assert_eq!(lines.len(), 1, "{e}");
        assert!(lines[0].starts_with("t.toml:25:13: "), "{e}");
        assert!(
            lines[0].contains("record.chunk_kib must be 1 to 65536 KiB"),
            "{e}"
        );
    }
}
