//! The `[supervision]` section and a robot's `supervision`: each level of the
//! resolution wins over the one below it key by key, bad values are reported at their
//! line and column with every other problem, and a file without the section gets
//! exactly the built-in policies.

use proptest::prelude::*;
use swarm::topology::{
    default_supervision, parse, Backoff, GiveUp, Intensity, Policy, Restart, TopologyError,
    DEFAULT_POLICY, DEFAULT_WORLD_POLICY,
};

mod common;
use common::{bad, ok, pos};

/// A valid file without `[supervision]`; robot 2 has a marker line to add keys after.
const GOOD: &str = r#"name = "sup"
units = "mm"

[time]
mode = "lockstep"
duration = 10

[field]
size = [3000, 3000]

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
region = { circle = { center = [1500, 2500], radius = 200 } }
# robot 2

[[robot]]
id = 7
start = [2500, 500]
region = { circle = { center = [500, 2500], radius = 200 } }

[graph]
shape = "chain"
"#;

/// `GOOD` with a `[supervision]` section (`body`, lines after the header) at its end.
fn with_section(body: &str) -> String {
    format!("{GOOD}\n[supervision]\n{body}")
}

/// `text` with robot 2's `supervision = ...` line.
fn with_robot_2(text: &str, table: &str) -> String {
    assert_eq!(text.matches("# robot 2").count(), 1);
    text.replacen("# robot 2", &format!("supervision = {table}"), 1)
}

/// The error has a diagnostic at `at` whose message contains every fragment.
fn expect(e: &TopologyError, at: (usize, usize), fragments: &[&str]) {
    let found = e
        .diagnostics
        .iter()
        .find(|d| (d.line, d.column) == at && fragments.iter().all(|f| d.message.contains(f)));
    let Some(d) = found else {
        panic!(
            "no diagnostic at {}:{} containing {fragments:?}; got:\n{e}",
            at.0, at.1
        );
    };
    assert!(d
        .headline()
        .starts_with(&format!("test.toml:{}:{}: ", at.0, at.1)));
}

/// Exactly one problem, at `needle`, saying every fragment.
fn only(text: &str, needle: &str, fragments: &[&str]) {
    let e = bad(text);
    assert_eq!(e.diagnostics.len(), 1, "expected one problem, got:\n{e}");
    expect(&e, pos(text, needle), fragments);
}

// ---------------------------------------------------------------- good files

#[test]
fn no_section_gives_exactly_the_built_in_policies() {
    let t = ok(GOOD);
    assert_eq!(t.supervision, default_supervision([1, 2, 7]));
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    // An empty section, or empty tables in it, are the same as none.
    let t = ok(&with_section("world = {}\ncamera = {}\nagents = {}\n"));
    assert_eq!(t.supervision, default_supervision([1, 2, 7]));
    let t = ok(&with_robot_2(&with_section(""), "{}"));
    assert_eq!(t.supervision, default_supervision([1, 2, 7]));
    // The built-in world ends the run when given up; the others do not.
    assert_eq!(t.supervision.world.on_give_up, GiveUp::EndRun);
    assert_eq!(t.supervision.camera.on_give_up, GiveUp::Continue);
    let agent = swarm::process::Process::Agent(7);
    assert_eq!(t.supervision.policy(agent), Some(&DEFAULT_POLICY));
    assert_eq!(
        t.supervision.policy(swarm::process::Process::Agent(8)),
        None
    );
}

#[test]
fn every_key_is_read_at_every_level() {
    let text = with_section(
        r#"restart = "always"
backoff = { first = 1, next = 0.5, factor = 3, max = 20, reset_after = 30 }
intensity = { restarts = 4, within = 100 }
on_give_up = "end-run"
world = { restart = "never", backoff = { first = 2 } }
camera = { on_give_up = "continue", intensity = { restarts = 0 } }
agents = { restart = "on-failure", backoff = { next = 0.25, reset_after = 0 }, intensity = { within = 0.5 } }
"#,
    );
    let text = with_robot_2(
        &text,
        r#"{ restart = "never", backoff = { factor = 1.5, max = 7 }, intensity = { restarts = 1000000 }, on_give_up = "continue" }"#,
    );
    let t = ok(&text);
    let s = &t.supervision;
    let top = Policy {
        restart: Restart::Always,
        backoff: Backoff {
            first_s: 1.0,
            next_s: 0.5,
            factor: 3.0,
            max_s: 20.0,
            reset_after_s: 30.0,
        },
        intensity: Intensity {
            max_restarts: 4,
            window_s: 100.0,
        },
        on_give_up: GiveUp::EndRun,
    };
    let mut world = top;
    world.restart = Restart::Never;
    world.backoff.first_s = 2.0;
    assert_eq!(s.world, world);
    let mut camera = top;
    camera.on_give_up = GiveUp::Continue;
    camera.intensity.max_restarts = 0;
    assert_eq!(s.camera, camera);
    let mut agents = top;
    agents.restart = Restart::OnFailure;
    agents.backoff.next_s = 0.25;
    agents.backoff.reset_after_s = 0.0;
    agents.intensity.window_s = 0.5;
    assert_eq!(s.agents[&1], agents);
    assert_eq!(s.agents[&7], agents);
    let mut two = agents;
    two.restart = Restart::Never;
    two.backoff.factor = 1.5;
    two.backoff.max_s = 7.0;
    two.intensity.max_restarts = 1_000_000;
    two.on_give_up = GiveUp::Continue;
    assert_eq!(s.agents[&2], two);
    assert_eq!(s.agents.len(), 3);
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
}

#[test]
fn the_robot_beats_the_agents_beat_the_top_beats_the_built_in() {
    // One key (backoff.max) at four levels, and a sibling key (next) at one only.
    let text = with_section("backoff = { max = 8 }\nagents = { backoff = { max = 7 } }\n");
    let text = with_robot_2(&text, "{ backoff = { max = 6 } }");
    let t = ok(&text);
    let s = &t.supervision;
    assert_eq!(s.agents[&2].backoff.max_s, 6.0, "the robot's own");
    assert_eq!(s.agents[&1].backoff.max_s, 7.0, "the agents'");
    assert_eq!(s.agents[&7].backoff.max_s, 7.0, "the agents'");
    assert_eq!(s.world.backoff.max_s, 8.0, "the top level's");
    assert_eq!(s.camera.backoff.max_s, 8.0, "the top level's");
    // The keys next to it stay at the built-in values: each is overridden on its own.
    for p in [&s.world, &s.camera, &s.agents[&1], &s.agents[&2]] {
        assert_eq!(p.backoff.next_s, DEFAULT_POLICY.backoff.next_s);
        assert_eq!(p.backoff.first_s, DEFAULT_POLICY.backoff.first_s);
        assert_eq!(p.intensity, DEFAULT_POLICY.intensity);
        assert_eq!(p.restart, DEFAULT_POLICY.restart);
    }
    // Without the robot's key the agents' level shows through; without the agents',
    // the top level; without any, the built-in.
    let t = ok(&with_section("backoff = { max = 8 }\n"));
    assert_eq!(t.supervision.agents[&2].backoff.max_s, 8.0);
    let t = ok(&with_robot_2(GOOD, "{ backoff = { next = 1 } }"));
    assert_eq!(t.supervision.agents[&2].backoff.max_s, 5.0);
    assert_eq!(t.supervision.agents[&2].backoff.next_s, 1.0);
    assert_eq!(t.supervision.agents[&1], DEFAULT_POLICY);
}

#[test]
fn a_written_top_level_give_up_applies_to_the_world_too() {
    let t = ok(&with_section("on_give_up = \"continue\"\n"));
    assert_eq!(t.supervision.world.on_give_up, GiveUp::Continue);
    // Other top-level keys leave the world's built-in give-up alone.
    let t = ok(&with_section("restart = \"always\"\n"));
    assert_eq!(t.supervision.world.on_give_up, GiveUp::EndRun);
    assert_eq!(t.supervision.world.restart, Restart::Always);
    // The world's own table beats the top level, both ways.
    let t = ok(&with_section(
        "on_give_up = \"continue\"\nworld = { on_give_up = \"end-run\" }\n",
    ));
    assert_eq!(t.supervision.world.on_give_up, GiveUp::EndRun);
    assert_eq!(t.supervision.camera.on_give_up, GiveUp::Continue);
    let t = ok(&with_section(
        "[supervision.agents]\non_give_up = \"end-run\"\n",
    ));
    assert_eq!(t.supervision.agents[&1].on_give_up, GiveUp::EndRun);
    assert_eq!(t.supervision.world, DEFAULT_WORLD_POLICY);
    assert_eq!(t.supervision.camera, DEFAULT_POLICY);
}

#[test]
fn sub_tables_may_be_written_as_headers() {
    let text = with_section(
        "restart = \"always\"\n[supervision.world]\nrestart = \"on-failure\"\n[supervision.world.backoff]\nfirst = 0.5\n[supervision.camera]\nintensity.restarts = 3\n",
    );
    let t = ok(&text);
    assert_eq!(t.supervision.world.restart, Restart::OnFailure);
    assert_eq!(t.supervision.world.backoff.first_s, 0.5);
    assert_eq!(t.supervision.camera.restart, Restart::Always);
    assert_eq!(t.supervision.camera.intensity.max_restarts, 3);
}

#[test]
fn read_backoff_gives_the_delays_it_describes() {
    let t = ok(&with_section(
        "backoff = { first = 0.5, next = 1, factor = 3, max = 5 }\n",
    ));
    let b = t.supervision.agents[&1].backoff;
    let delays: Vec<f64> = (0..5).map(|n| b.delay_s(n)).collect();
    assert_eq!(delays, vec![0.5, 1.0, 3.0, 5.0, 5.0]);
    // next above max is legal: it is capped.
    let t = ok(&with_section("backoff = { next = 9, max = 2 }\n"));
    assert_eq!(t.supervision.camera.backoff.delay_s(1), 2.0);
    // A first delay equal to the cap is legal too.
    ok(&with_section("backoff = { first = 2, max = 2 }\n"));
}

#[test]
fn a_world_that_never_restarts_may_end_the_run_or_restart_and_continue() {
    let t = ok(&with_section("world = { restart = \"never\" }\n"));
    assert_eq!(t.supervision.world.restart, Restart::Never);
    assert_eq!(t.supervision.world.on_give_up, GiveUp::EndRun);
    // Never restarting and continuing is legal for the others.
    let t = ok(&with_section(
        "restart = \"never\"\nworld = { restart = \"always\" }\non_give_up = \"continue\"\n",
    ));
    assert_eq!(t.supervision.camera.restart, Restart::Never);
    assert_eq!(t.supervision.world.on_give_up, GiveUp::Continue);
}

// ---------------------------------------------------------------- bad files

#[test]
fn times_must_be_finite_and_not_negative() {
    for (key, value, fragment) in [
        (
            "first",
            "-1",
            "supervision.backoff.first must not be negative, got -1 s",
        ),
        (
            "next",
            "nan",
            "supervision.backoff.next must be a finite number, got nan s",
        ),
        (
            "max",
            "inf",
            "supervision.backoff.max must be a finite number",
        ),
        (
            "max",
            "-0.5",
            "supervision.backoff.max must not be negative",
        ),
        (
            "reset_after",
            "-10",
            "supervision.backoff.reset_after must not be negative",
        ),
    ] {
        let text = with_section(&format!("backoff = {{ {key} = {value} }}\n"));
        only(&text, &format!("{key} = @{value}"), &[fragment]);
    }
    let text = with_section("intensity = { within = 0 }\n");
    only(
        &text,
        "within = @0",
        &["supervision.intensity.within must be positive, got 0 s"],
    );
    let text = with_section("intensity = { within = -inf }\n");
    only(&text, "within = @-inf", &["must be a finite number"]);
}

#[test]
fn the_factor_must_be_finite_and_at_least_one() {
    let text = with_section("agents = { backoff = { factor = 0.5 } }\n");
    only(
        &text,
        "factor = @0.5",
        &[
            "supervision.agents.backoff.factor must be at least 1",
            "got 0.5",
        ],
    );
    let text = with_section("backoff = { factor = nan }\n");
    only(&text, "factor = @nan", &["factor must be a finite number"]);
    ok(&with_section("backoff = { factor = 1 }\n"));
}

#[test]
fn restarts_must_be_an_integer_in_range() {
    for value in ["-1", "1000001", "9223372036854775807"] {
        let text = with_section(&format!("intensity = {{ restarts = {value} }}\n"));
        only(
            &text,
            &format!("restarts = @{value}"),
            &[
                "supervision.intensity.restarts must be 0 to 1000000",
                &format!("got {value}"),
            ],
        );
    }
    let text = with_section("camera = { intensity = { restarts = 2.5 } }\n");
    only(
        &text,
        "restarts = @2.5",
        &["supervision.camera.intensity.restarts must be an integer"],
    );
    let text = with_section("intensity = { restarts = \"ten\" }\n");
    only(&text, "\"ten\"", &["must be an integer", "string"]);
}

#[test]
fn keywords_are_checked_with_suggestions() {
    let text = with_section("restart = \"on_failure\"\n");
    only(
        &text,
        "\"on_failure\"",
        &[
            "unknown restart policy \"on_failure\"",
            "did you mean \"on-failure\"?",
            "\"always\", \"on-failure\" or \"never\"",
        ],
    );
    let text = with_section("world = { on_give_up = \"endrun\" }\n");
    only(
        &text,
        "\"endrun\"",
        &[
            "unknown give-up action \"endrun\"",
            "did you mean \"end-run\"?",
        ],
    );
    let text = with_robot_2(GOOD, "{ restart = \"sometimes\" }");
    only(
        &text,
        "\"sometimes\"",
        &["unknown restart policy \"sometimes\"; expected \"always\""],
    );
    let text = with_section("restart = true\n");
    only(
        &text,
        "restart = @true",
        &["supervision.restart must be a string", "boolean"],
    );
}

#[test]
fn unknown_keys_are_errors_at_every_level() {
    let text = with_section("restrat = \"always\"\n");
    only(
        &text,
        "restrat",
        &[
            "unknown key `restrat` in [supervision]",
            "did you mean `restart`?",
        ],
    );
    let text = with_section("wrold = { restart = \"always\" }\n");
    only(
        &text,
        "wrold",
        &["unknown key `wrold`", "did you mean `world`?"],
    );
    let text = with_section("world = { on_give_upp = \"end-run\" }\n");
    only(
        &text,
        "on_give_upp",
        &[
            "unknown key `on_give_upp` in [supervision.world]",
            "did you mean `on_give_up`?",
        ],
    );
    let text = with_section("agents = { backoff = { frist = 1 } }\n");
    only(
        &text,
        "frist",
        &[
            "unknown key `frist` in [supervision.agents.backoff]",
            "did you mean `first`?",
        ],
    );
    let text = with_section("intensity = { restarts = 1, window = 60 }\n");
    only(&text, "window", &["unknown key `window`", "`within`"]);
    // The processes' tables are not policies of their own: no nesting.
    let text = with_section("world = { camera = {} }\n");
    only(
        &text,
        "camera = {}",
        &["unknown key `camera` in [supervision.world]", "`restart`"],
    );
    let text = with_robot_2(GOOD, "{ agents = { restart = \"never\" } }");
    only(
        &text,
        "agents",
        &["robot 2: unknown key `agents` in [supervision]"],
    );
    let text = with_section("banana = 1\n");
    only(
        &text,
        "banana",
        &[
            "unknown key `banana` in [supervision]; expected",
            "`agents`",
        ],
    );
}

#[test]
fn tables_must_be_tables() {
    let text = format!("supervision = \"never\"\n{GOOD}");
    only(
        &text,
        "\"never\"",
        &[
            "supervision must be a table of restart-policy keys",
            "got string",
        ],
    );
    let text = with_section("world = \"always\"\n");
    only(
        &text,
        "\"always\"",
        &["supervision.world must be a table", "got string"],
    );
    let text = with_robot_2(GOOD, "\"never\"");
    only(
        &text,
        "\"never\"",
        &["robot 2: supervision must be a table"],
    );
    let text = with_section("backoff = 5\n");
    only(
        &text,
        "backoff = @5",
        &["supervision.backoff must be a table", "integer"],
    );
}

#[test]
fn a_first_delay_above_the_cap_is_reported_once_for_everyone_it_affects() {
    let text = with_section("backoff = { first = 10 }\n");
    only(
        &text,
        "first = @10",
        &[
            "first delay above the cap for the world, the camera, the recorder and every agent",
            "supervision.backoff.first = 10 s, but the backoff's max is 5 s (the built-in default)",
        ],
    );
    // The cap from another table: only those that have both are affected.
    let text = with_section(
        "backoff = { first = 6 }\nagents = { backoff = { max = 10 } }\ncamera = { backoff = { max = 7 } }\n",
    );
    only(
        &text,
        "first = @6",
        &[
            "first delay above the cap for the world and the recorder: ",
            "the built-in default",
        ],
    );
    let text =
        with_section("backoff = { first = 3, max = 10 }\ncamera = { backoff = { max = 2 } }\n");
    let line = pos(&text, "camera").0;
    only(
        &text,
        "first = @3",
        &[
            "first delay above the cap for the camera: ",
            &format!("max is 2 s (supervision.camera.backoff.max, line {line})"),
        ],
    );
    // A robot's own first delay over the agents' cap: that agent only.
    let text = with_robot_2(
        &with_section("agents = { backoff = { max = 1 } }\n"),
        "{ backoff = { first = 1.5 } }",
    );
    only(
        &text,
        "first = @1.5",
        &["first delay above the cap for agent 2: supervision.backoff.first = 1.5 s"],
    );
    // Two pairs of keys: two errors, each where its first delay is written.
    let text = with_robot_2(
        &with_section("world = { backoff = { first = 9, max = 1 } }\n"),
        "{ backoff = { first = 6 } }",
    );
    let e = bad(&text);
    assert_eq!(e.diagnostics.len(), 2, "{e}");
    expect(&e, pos(&text, "first = @9"), &["for the world: "]);
    expect(&e, pos(&text, "first = @6"), &["for agent 2: "]);
}

#[test]
fn the_run_cannot_continue_without_its_world() {
    let text = with_section("world = { restart = \"never\", on_give_up = \"continue\" }\n");
    only(
        &text,
        "\"continue\"",
        &[
            "the run cannot continue without its world",
            "supervision.world.restart = \"never\"",
            "supervision.world.on_give_up = \"continue\"",
            "on_give_up = \"end-run\" in [supervision.world]",
        ],
    );
    // The contradiction may come from the top level, in part or in whole.
    let text = with_section("on_give_up = \"continue\"\nworld = { restart = \"never\" }\n");
    only(
        &text,
        "\"continue\"",
        &[
            "the run cannot continue without its world",
            "supervision.on_give_up = \"continue\"",
        ],
    );
    let text = with_section("restart = \"never\"\non_give_up = \"continue\"\n");
    only(
        &text,
        "\"continue\"",
        &["the run cannot continue without its world"],
    );
    // The world's own end-run resolves it.
    ok(&with_section(
        "restart = \"never\"\non_give_up = \"continue\"\nworld = { on_give_up = \"end-run\" }\n",
    ));
}

#[test]
fn cross_checks_run_beside_bad_keys_but_not_on_them() {
    // A bad keyword elsewhere hides neither the cap nor the world's contradiction.
    let text = with_section(
        "restart = \"on_failure\"\nbackoff = { first = 10 }\nworld = { restart = \"never\" }\non_give_up = \"continue\"\n",
    );
    let e = bad(&text);
    assert_eq!(e.diagnostics.len(), 3, "{e}");
    expect(
        &e,
        pos(&text, "\"on_failure\""),
        &["unknown restart policy"],
    );
    expect(
        &e,
        pos(&text, "first = @10"),
        &["first delay above the cap for the world, the camera, the recorder and every agent"],
    );
    expect(
        &e,
        pos(&text, "\"continue\""),
        &["the run cannot continue without its world"],
    );
    // A bad cap or first delay is reported as itself, not also as a cap below the first.
    only(
        &with_section("backoff = { first = 10, max = nan }\n"),
        "max = @nan",
        &["supervision.backoff.max must be a finite number"],
    );
    only(
        &with_section("backoff = { first = 10, max = 2, x = 1 }\n"),
        "x = 1",
        &["unknown key `x` in [supervision.backoff]"],
    );
    let text = with_robot_2(GOOD, "{ backoff = { first = 10 }, intensity = 3 }");
    let e = bad(&text);
    assert_eq!(e.diagnostics.len(), 2, "{e}");
    expect(&e, pos(&text, "first = @10"), &["the cap for agent 2:"]);
    expect(
        &e,
        pos(&text, "intensity = @3"),
        &["robot 2: supervision.intensity must be a table"],
    );
    // A bad give-up makes no contradiction.
    only(
        &with_section("world = { restart = \"never\", on_give_up = \"contineu\" }\n"),
        "\"contineu\"",
        &["did you mean \"continue\"?"],
    );
}

#[test]
fn every_problem_is_reported_at_once() {
    let text = with_section(
        r#"restart = "nope"
backoff = { first = -1, factor = 0 }
intensity = { restarts = -3, within = 0 }
wat = 1
world = { on_give_up = "maybe" }
camera = { backoff = { frist = 1 } }
agents = { restart = 3 }
"#,
    );
    let text = with_robot_2(&text, "{ backoff = { max = -2 }, typo = 1 }");
    // And the robot's other problems are still found.
    let text = text.replacen(
        "center = [1500, 2500], radius = 200",
        "center = [1500, 2500], radius = -200",
        1,
    );
    let e = bad(&text);
    let wanted: &[(&str, &str)] = &[
        ("\"nope\"", "unknown restart policy"),
        ("first = @-1", "must not be negative"),
        ("factor = @0", "must be at least 1"),
        ("restarts = @-3", "must be 0 to 1000000"),
        ("within = @0", "must be positive"),
        ("wat", "unknown key `wat`"),
        ("\"maybe\"", "unknown give-up action"),
        ("frist", "unknown key `frist`"),
        (
            "restart = @3",
            "supervision.agents.restart must be a string",
        ),
        (
            "max = @-2",
            "robot 2: supervision.backoff.max must not be negative",
        ),
        ("typo", "robot 2: unknown key `typo` in [supervision]"),
        ("radius = @-200", "robot 2: radius must be positive"),
    ];
    for (needle, fragment) in wanted {
        expect(&e, pos(&text, needle), &[fragment]);
    }
    assert_eq!(e.diagnostics.len(), wanted.len(), "{e}");
    // In file order.
    let at: Vec<(usize, usize)> = e.diagnostics.iter().map(|d| (d.line, d.column)).collect();
    let mut sorted = at.clone();
    sorted.sort();
    assert_eq!(at, sorted);
}

#[test]
fn a_bad_robot_policy_does_not_hide_graph_checks() {
    // The robots are all read even when one's supervision is bad, so the graph's robot
    // ids are still checked.
    let text =
        with_robot_2(GOOD, "{ restart = \"x\" }").replace("shape = \"chain\"", "edges = [[1, 9]]");
    let e = bad(&text);
    assert_eq!(e.diagnostics.len(), 2, "{e}");
    expect(&e, pos(&text, "\"x\""), &["unknown restart policy"]);
    expect(
        &e,
        pos(&text, "@9]]"),
        &["robot 9, which is not in the file"],
    );
}

// ---------------------------------------------------------------- never panics

const RICH: &str = r#"
[supervision]
restart = "on-failure"
backoff = { first = 0, next = 0.1, factor = 2, max = 5, reset_after = 10 }
intensity = { restarts = 10, within = 60 }
on_give_up = "continue"
world = { restart = "always", on_give_up = "end-run" }
camera = { backoff = { max = 1 } }
agents = { intensity = { restarts = 0 } }
"#;

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    /// Replacing a value of the section by another value, or deleting a line, never
    /// panics, and errors always have a place.
    #[test]
    fn edited_sections_never_panic(edits in prop::collection::vec((any::<usize>(), any::<usize>()), 1..4)) {
        const VALUES: &[&str] = &[
            "0", "-1", "0.5", "1e300", "nan", "inf", "1000001", "\"never\"", "\"end-run\"",
            "\"x\"", "true", "[]", "{}", "{ first = 9 }", "{ restarts = -1 }",
            "{ restart = \"never\", on_give_up = \"continue\" }", "{ a = { b = 1 } }",
        ];
        let mut lines: Vec<String> = with_robot_2(&format!("{GOOD}{RICH}"), "{ backoff = { first = 1 } }")
            .lines()
            .map(str::to_string)
            .collect();
        for (line, value) in edits {
            let i = line % lines.len();
            if value % 5 == 0 {
                lines.remove(i);
            } else if let Some((key, _)) = lines[i].split_once(" = ") {
                lines[i] = format!("{key} = {}", VALUES[value % VALUES.len()]);
            }
        }
        let text = lines.join("\n");
        match parse(&text, "m.toml") {
            Ok(t) => prop_assert_eq!(t.supervision.agents.len(), t.robots.len()),
            Err(e) => {
                for d in &e.diagnostics {
                    prop_assert!(d.line >= 1 && d.column >= 1, "{}", d);
                }
            }
        }
    }
}
