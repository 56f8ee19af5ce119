//! Seed 000's circle formation end to end: the real supervisor starts the real world
//! (Nomad 200 bodies, sonar and infrared rings, or ideal points with perfect
//! sensing) and one agent process per robot, each seeing only what its own sensors
//! tell it; the assertions are on `summary.json`, whose circle figures come from
//! the robots' true positions (the world's last state).
//!
//! Lockstep runs of one seed repeat bit for bit, so what a test asserts of a seed's
//! run is what that run always does, however loaded the machine.

use e2e::{number as f, run_patient};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(900);

fn circle(s: &serde_json::Value) -> &serde_json::Value {
    let c = &s["formation"];
    assert!(
        c["circle_radius_m"].is_number(),
        "a circle's figures in the summary: {s:#}"
    );
    c
}

/// Seed 000's modified circle (Figure 9) on six Nomads: a round circle about the
/// desired radius, the robots spread around it, one group, no contact.
#[test]
fn the_modified_circle_forms_on_nomads_with_no_contact() {
    let done = run_patient("circle-modified", "circle-modified.toml", &[], LIMIT);
    let s = done.assert_ended(0, &[]);
    let c = circle(&s);
    assert_eq!(s["contacts"], 0, "{s:#}");
    assert_eq!(c["groups"], 1, "{c:#}");
    // Round: the robots' RMS distance to the fitted circle under a tenth of its
    // radius, and the radius within a quarter of the 28 in asked.
    assert!(f(c, "radial_rms_ratio") < 0.1, "{c:#}");
    let ratio = f(c, "radius_ratio");
    assert!(ratio > 0.75 && ratio < 1.25, "{c:#}");
    // Around it, not bunched on one side: the angular gaps vary by less than a
    // third of their mean.
    assert!(f(c, "angular_cv") < 0.33, "{c:#}");
}

/// Sugihara and Suzuki's circle on the ideal points it was written for: they come to
/// rest on a circle short of the desired radius.
#[test]
fn the_existing_circle_forms_on_ideal_points_short_of_its_radius() {
    let done = run_patient(
        "circle-ideal",
        "circle-existing-ideal.toml",
        &["--duration", "300"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    let c = circle(&s);
    assert_eq!(c["formed"], true, "{c:#}");
    assert!(f(c, "time_to_form_s") < 300.0, "{c:#}");
    assert_eq!(c["groups"], 1, "{c:#}");
    let ratio = f(c, "radius_ratio");
    assert!(ratio < 1.0 && ratio > 0.8, "{c:#}");
}

/// Two lockstep runs of merge-then-circle (its stages: merging, asleep, seeking
/// space) end in the same world to the bit.
#[test]
fn lockstep_circle_runs_repeat_bit_for_bit() {
    let args = ["--duration", "300"];
    let a = run_patient("circle-repeat-a", "circle-merge-120.toml", &args, LIMIT);
    let b = run_patient("circle-repeat-b", "circle-merge-120.toml", &args, LIMIT);
    let (sa, sb) = (a.assert_ended(0, &[]), b.assert_ended(0, &[]));
    assert_eq!(sa["final_poses"], sb["final_poses"]);
    for key in [
        "circle_centre_m",
        "circle_radius_m",
        "radial_rms_m",
        "angular_cv",
        "groups",
        "width_ratio",
        "contacts",
        "perception",
    ] {
        assert_eq!(sa["formation"][key], sb["formation"][key], "{key}");
    }
}

/// Figure 8(b): the existing circle asked for 120 in on robots whose sonars (150 in
/// here) cannot see across it breaks into separate groups.
#[test]
fn the_existing_circle_at_120_in_breaks_into_groups() {
    let done = run_patient(
        "circle-120",
        "circle-existing-120.toml",
        &["--duration", "900"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    let c = circle(&s);
    assert!(c["groups"].as_u64().unwrap() >= 2, "{c:#}");
}

/// Figure 11: merge-then-circle forms a circle wider than the sonars see across
/// (seed 12: one of the seeds whose ring closes, see README.md's table). Each robot
/// moves `r` out from its place in the merged cluster, so the circle is wider than
/// `r` by about the cluster's radius.
#[test]
fn merge_then_circle_forms_a_circle_wider_than_the_sonars_reach() {
    let done = run_patient(
        "circle-merge",
        "circle-merge-120.toml",
        &["--seed", "12"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    let c = circle(&s);
    assert_eq!(c["groups"], 1, "{c:#}");
    assert!(f(c, "radial_rms_ratio") < 0.1, "{c:#}");
    let ratio = f(c, "radius_ratio");
    assert!(ratio > 1.0 && ratio < 1.4, "{c:#}");
    // Across the circle is farther than a robot's rings reach.
    assert!(
        2.0 * f(c, "circle_radius_m") > f(c, "sensing_range_m"),
        "{c:#}"
    );
    assert_eq!(s["contacts"], 0, "{s:#}");
}

/// Figure 12: the limited range. Six Nomads start anywhere in a 60 by 50 ft field,
/// most out of each other's sonar range; each finds a wall, goes round three
/// corners, works out the field's centre in its own frame, goes there, and the team
/// ends in one group about the centre, in a rough circle.
#[test]
fn the_limited_range_gathers_every_robot_from_the_large_field() {
    let done = run_patient("circle-limited", "circle-limited-range.toml", &[], LIMIT);
    let s = done.assert_ended(0, &[]);
    let c = circle(&s);
    assert_eq!(c["groups"], 1, "{c:#}");
    let inch = 0.0254;
    let (cx, cy) = (360.0 * inch, 300.0 * inch);
    for p in s["final_poses"].as_array().unwrap() {
        let d = (f(p, "x_m") - cx).hypot(f(p, "y_m") - cy);
        assert!(
            d < 100.0 * inch,
            "robot {} ends {d} m from the centre: {s:#}",
            p["id"]
        );
    }
    assert_eq!(s["contacts"], 0, "{s:#}");
}
