//! `[[driver]]`: the driver's schedule as the checker reads it, and every bad value
//! reported where it is written (file:line:column).

mod common;
use common::{expect_at, ok};

const DRIVEN: &str = include_str!("../../topologies/driver-line-circle.toml");
const NOMADS: &str = include_str!("../../topologies/line-modified.toml");
const RENDEZVOUS: &str = include_str!("../../topologies/thesis-circles.toml");

#[test]
fn the_scenario_s_schedule_is_read_in_si_with_its_laws() {
    let t = ok(DRIVEN);
    assert_eq!(t.driver.len(), 2);
    let c = &t.driver[0];
    assert_eq!((c.at_s, c.formation.name()), (200.0, "circle"));
    assert_eq!(c.law.map(|l| l.name()), Some("circle-modified"));
    assert!((c.radius_m.unwrap() - 28.0 * 0.0254).abs() < 1e-12);
    // No law named: the topology's own line law.
    assert_eq!(t.driver[1].law.map(|l| l.name()), Some("line-modified"));
}

#[test]
fn bad_driver_commands_are_reported_where_they_are_written() {
    let t = DRIVEN.replace("at = 500", "at = 100");
    expect_at(&t, "at = @100", &["increasing time"]);
    let t = DRIVEN.replace("at = 500", "at = 5000");
    expect_at(&t, "at = @5000", &["duration"]);
    let t = DRIVEN.replace("formation = \"line\"", "formation = \"square\"");
    expect_at(
        &t,
        "formation = @\"square\"",
        &["unknown driver formation", "\"circle\""],
    );
    let t = DRIVEN.replace("law = \"circle-modified\"", "law = \"line-existing\"");
    expect_at(&t, "law = @\"line-existing\"", &["does not fit"]);
    let t = DRIVEN.replace("radius = 28\n", "");
    expect_at(&t, "formation = @\"circle\"", &["needs `radius`"]);
    let t = DRIVEN.replace("formation = \"line\"", "formation = \"rendezvous\"");
    expect_at(
        &t,
        "formation = @\"rendezvous\"",
        &["rendezvous needs", "line-modified"],
    );
    let t = format!("{NOMADS}\n[[driver]]\nat = 10\nformation = \"circle\"\nradius = 5\n");
    expect_at(&t, "radius = @5\n", &["body radius"]);
    let t = format!("{RENDEZVOUS}\n[[driver]]\nat = 1\nformation = \"line\"\n");
    expect_at(&t, "formation = @\"line\"\n", &["formation agents"]);
    let t = format!(
        "{RENDEZVOUS}\n[[driver]]\nat = 1\nformation = \"rendezvous\"\nregions = [{{ robot = 99, region = {{ circle = {{ center = [0, 0], radius = 1 }} }} }}]\n"
    );
    expect_at(&t, "robot = @99", &["no robot 99"]);
}

#[test]
fn a_rendezvous_command_gives_robots_new_regions() {
    let t = format!(
        "{RENDEZVOUS}\n[[driver]]\nat = 1\nformation = \"rendezvous\"\nregions = [{{ robot = 1, region = {{ circle = {{ center = [0, 0], radius = 1 }} }} }}]\n"
    );
    let t = ok(&t);
    assert_eq!(t.driver[0].regions.len(), 1);
    assert_eq!(t.driver[0].regions[0].0, 1);
}
