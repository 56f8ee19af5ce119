//! Seed 000's keys in the topology file: a good formation file gives the Nomad 200's
//! figures and the rings' defaults in SI; random starts repeat per seed and differ
//! between seeds; every bad value is reported at its line and column.

use swarm::topology::{Avoid, Law, RobotKind, SensingKind};

mod common;
use common::{bad, expect_at, ok};

/// A formation file in inches that the bad files below are made from.
const GOOD: &str = r#"name = "line"
seed = 7
units = "in"

[time]
mode = "lockstep"
duration = 60
control_period = 0.05

[field]
size = [240, 240]

[robot_model]
kind = "nomad200"

[algorithm]
law = "line-modified"
step = 12
cutoff = 18

[sensing]
sonar = { beams = 16, cone_deg = 25, min = 17, max = 255, noise = 0.01 }
infrared = { beams = 16, max = 24 }
sweep_deg = 22.5

[activation]
awake = [3, 6]
asleep = [1, 4]

[random_start]
region = { box = { min = [60, 60], max = [180, 180] } }
clearance = 6

[[robot]]
id = 1
start = "random"

[[robot]]
id = 2
start = "random"

[[robot]]
id = 3
start = [30, 30]
"#;

fn with(old: &str, new: &str) -> String {
    assert_eq!(GOOD.matches(old).count(), 1, "`{old}` must occur once");
    GOOD.replacen(old, new, 1)
}

const IN: f64 = 0.0254;

#[test]
fn a_formation_file_gives_the_nomads_figures_in_si() {
    let t = ok(GOOD);
    assert_eq!(t.algorithm.law, Law::LineModified);
    let f = t.algorithm.formation.expect("formation parameters");
    assert!((f.step_m - 12.0 * IN).abs() < 1e-12 && (f.cutoff_m - 18.0 * IN).abs() < 1e-12);
    assert_eq!(f.avoid, Avoid::PotentialField);
    let r = &t.robots[0].params;
    assert_eq!(r.kind, RobotKind::Nomad200);
    assert!((r.body_radius_m - 9.0 * IN).abs() < 1e-12);
    assert!((r.max_wheel_speed_m_s - 20.0 * IN).abs() < 1e-12);
    assert!((r.steer.max_rate_rad_s - 60f64.to_radians()).abs() < 1e-12);
    let s = t.sensing.expect("sensing");
    assert_eq!(s.kind, SensingKind::Ring);
    assert_eq!((s.sonar.beams, s.infrared.beams), (16, 16));
    assert!((s.sonar.min_m - 17.0 * IN).abs() < 1e-12 && (s.sonar.max_m - 255.0 * IN).abs() < 1e-9);
    assert!((s.sonar.half_angle_rad - 12.5f64.to_radians()).abs() < 1e-12);
    assert!((s.infrared.max_m - 24.0 * IN).abs() < 1e-12);
    assert!((s.sweep_s() - 0.25).abs() < 1e-12);
    assert_eq!(t.activation.unwrap().awake_s, (3.0, 6.0));
    // No camera, no graph: seed 000's robots neither see from above nor talk.
    assert!(!t.camera.enabled);
    assert!(t.graph.edges.is_empty());
}

#[test]
fn random_starts_repeat_for_a_seed_stay_in_their_region_and_apart() {
    let a = ok(GOOD);
    let b = ok(GOOD);
    assert_eq!(a.robots, b.robots);
    let other = ok(&with("seed = 7", "seed = 8"));
    assert_ne!(a.robots[0].start, other.robots[0].start);
    let r = a.robots[0].params.body_radius_m;
    for s in &a.robots[..2] {
        let p = s.start / IN;
        assert!(p.x >= 60.0 + 9.0 - 1e-9 && p.x <= 180.0 - 9.0 + 1e-9, "{p}");
        assert!(p.y >= 60.0 + 9.0 - 1e-9 && p.y <= 180.0 - 9.0 + 1e-9, "{p}");
    }
    for (i, x) in a.robots.iter().enumerate() {
        for y in &a.robots[..i] {
            assert!((x.start - y.start).norm() >= 2.0 * r + 6.0 * IN - 1e-9);
        }
    }
    // The fixed start is where it was written.
    assert!((a.robots[2].start / IN - nalgebra::Point2::new(30.0, 30.0)).norm() < 1e-9);
}

#[test]
fn ideal_points_sense_perfectly_and_a_ring_on_them_is_refused() {
    let t = ok(&with("kind = \"nomad200\"", "kind = \"ideal\"")
        .replace("[sensing]\n", "[sensing]\nkind = \"perfect\"\n"));
    assert_eq!(t.sensing.unwrap().kind, SensingKind::Perfect);
    let text = with("kind = \"nomad200\"", "kind = \"ideal\"")
        .replace("[sensing]\n", "[sensing]\nkind = \"ring\"\n");
    expect_at(
        &text,
        "kind = @\"ring\"",
        &["ideal point robots have no body"],
    );
}

#[test]
fn each_bad_formation_value_is_reported_where_it_is_written() {
    expect_at(
        &with("beams = 16, cone", "beams = 0, cone"),
        "beams = @0",
        &["sensing.sonar.beams must be 1 to 360"],
    );
    expect_at(
        &with("min = 17", "min = -17"),
        "min = @-17",
        &["sensing.sonar.min", "must not be negative"],
    );
    expect_at(
        &with("max = 255", "max = 10"),
        "max = @10",
        &["max (10 in) must be more than min (17 in)"],
    );
    expect_at(
        &with("cone_deg = 25", "cone_deg = 200"),
        "cone_deg = @200",
        &["at most 180"],
    );
    expect_at(
        &with("noise = 0.01", "noise = 1.5"),
        "noise = @1.5",
        &["between 0 and 1"],
    );
    expect_at(
        &with("awake = [3, 6]", "awake = [6, 3]"),
        "awake = [6, @3]",
        &["activation.awake: max (3 s) is below min (6 s)"],
    );
    expect_at(
        &with("asleep = [1, 4]", "asleep = [-1, 4]"),
        "asleep = [@-1",
        &["activation.asleep min", "must not be negative"],
    );
    expect_at(
        &with("step = 12", "step = -12"),
        "step = @-12",
        &["algorithm.step", "must be positive"],
    );
    expect_at(
        &with("cutoff = 18", "cutoff = 6"),
        "cutoff = @6",
        &["must be more than the body radius"],
    );
    expect_at(
        &with(
            "law = \"line-modified\"",
            "law = \"line-modified\"\navoid = \"swerve\"",
        ),
        "avoid = @\"swerve\"",
        &["unknown avoidance \"swerve\"", "left-swerve"],
    );
    expect_at(
        &with("kind = \"nomad200\"", "kind = \"create\""),
        "kind = @\"create\"",
        &["the line-modified law is seed 000's", "nomad200"],
    );
    expect_at(
        &with("id = 3\nstart = [30, 30]", "id = 3\nstart = \"anywhere\""),
        "start = @\"anywhere\"",
        &["robot 3: start must be [x, y] or \"random\""],
    );
    expect_at(
        &with("clearance = 6", "clearance = 6\nreigon = 1"),
        "@reigon = 1",
        &["reigon"],
    );
    // Too many robots for the region: said at the table, with the numbers.
    let crowded = with(
        "region = { box = { min = [60, 60], max = [180, 180] } }",
        "region = { box = { min = [60, 60], max = [90, 90] } }",
    );
    expect_at(&crowded, "@[random_start]", &["no room for a random start"]);
    // A random start without the table to draw it in.
    let text = GOOD.replace(
        "[random_start]\nregion = { box = { min = [60, 60], max = [180, 180] } }\nclearance = 6\n",
        "",
    );
    expect_at(
        &text,
        "start = @\"random\"",
        &["needs a [random_start] table"],
    );
    // Steering is a synchronous drive's.
    let text = GOOD
        .replace(
            "kind = \"nomad200\"",
            "kind = \"ideal\"\nmax_steer_rate_deg_s = 30",
        )
        .replace("[sensing]\n", "[sensing]\nkind = \"perfect\"\n");
    expect_at(
        &text,
        "max_steer_rate_deg_s = @30",
        &["synchronous drive's", "not for kind \"ideal\""],
    );
}

#[test]
fn rendezvous_files_warn_of_formation_tables_and_formation_files_of_rendezvous_keys() {
    let t = ok(&with("cutoff = 18", "cutoff = 18\nalpha = 3"));
    assert!(
        t.warnings
            .iter()
            .any(|w| w.contains("algorithm.alpha is a rendezvous law's")),
        "{:?}",
        t.warnings
    );
    let t = ok(&format!("{GOOD}\n[graph]\nshape = \"ring\"\n"));
    assert!(
        t.warnings.iter().any(|w| w.contains("do not communicate")),
        "{:?}",
        t.warnings
    );
}

/// The circle laws: `radius` in SI, merge-then-circle's keys with their defaults.
#[test]
fn a_circle_file_gives_its_radius_and_merge_keys_in_si() {
    let t = ok(&with(
        "law = \"line-modified\"",
        "law = \"circle-merge\"\nradius = 120\nmerge_sleep = 90",
    ));
    assert_eq!(t.algorithm.law, Law::CircleMerge);
    let f = t.algorithm.formation.unwrap();
    assert!((f.radius_m.unwrap() - 120.0 * IN).abs() < 1e-12);
    assert_eq!(f.merge.sleep_s, 90.0);
    // The paper's slow speed, 1 in/s, where the file says none.
    assert!((f.merge.slow_speed_m_s - IN).abs() < 1e-12);
    assert_eq!(f.merge.slow_iterations, 3);
    // A line law has no radius.
    assert_eq!(ok(GOOD).algorithm.formation.unwrap().radius_m, None);
}

#[test]
fn a_circle_law_needs_a_radius_more_than_a_body_and_warns_when_bodies_cannot_fit() {
    let text = with("law = \"line-modified\"", "law = \"circle-modified\"");
    let e = bad(&text);
    assert!(e.to_string().contains("missing `radius`"), "{e}");
    // 5 in, under the Nomad's 9 in radius.
    let text = with(
        "law = \"line-modified\"",
        "law = \"circle-existing\"\nradius = 5",
    );
    expect_at(
        &text,
        "radius = @5",
        &["must be more than the body radius", "9 in"],
    );
    // 9.5 in is 59.7 in around: three bodies of 18 in fit, eight do not.
    let t = ok(&with(
        "law = \"line-modified\"",
        "law = \"circle-existing\"\nradius = 9.5",
    ));
    assert!(
        !t.warnings.iter().any(|w| w.contains("cannot all stand")),
        "{:?}",
        t.warnings
    );
    let crowded = with(
        "law = \"line-modified\"",
        "law = \"circle-existing\"\nradius = 9.5",
    )
    .replace(
        "[[robot]]\nid = 3\nstart = [30, 30]\n",
        &(3..=8)
            .map(|i| format!("[[robot]]\nid = {i}\nstart = \"random\"\n"))
            .collect::<String>(),
    );
    let t = ok(&crowded);
    assert!(
        t.warnings.iter().any(|w| w.contains("cannot all stand")),
        "{:?}",
        t.warnings
    );
    // Merge keys on a law that does not merge: a warning, not an error.
    let t = ok(&with(
        "law = \"line-modified\"",
        "law = \"circle-existing\"\nradius = 28\nmerge_sleep = 30",
    ));
    assert!(
        t.warnings.iter().any(|w| w.contains("merge_sleep")),
        "{:?}",
        t.warnings
    );
    // And a bad N.
    let text = with(
        "law = \"line-modified\"",
        "law = \"circle-merge\"\nradius = 28\nslow_iterations = 0",
    );
    expect_at(
        &text,
        "slow_iterations = @0",
        &["slow_iterations", "from 1 to 1000"],
    );
}
