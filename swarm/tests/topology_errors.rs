//! The topology loader, from outside: bad files give the right line, column and
//! problem; good files give the right SI values; graph shapes give the right edges;
//! warnings fire when they should; and no input makes it panic.

use nalgebra::{Point2, Vector2};
use proptest::prelude::*;
use swarm::geometry::Region;
use swarm::topology::{
    load, parse, CameraParams, Law, Mode, RobotKind, RobotParams, TopologyError, Unit,
    MAX_DURATION_S, MAX_LENGTH_M,
};

mod common;
use common::{bad, ok, pos};

/// A complete, valid file in millimetres that the bad files below are made from.
const GOOD: &str = r#"name = "base"
seed = 3
units = "mm"

[time]
mode = "lockstep"
duration = 60
physics_hz = 1000

[field]
size = [4000, 3000]

[robot_model]
kind = "create"

[algorithm]
law = "scaled"
alpha = 20
beta = 0.1

[[robot]]
id = 1
start = [500, 500]
heading_deg = 90
region = { circle = { center = [3000, 2500], radius = 300 } }

[[robot]]
id = 2
start = [1000, 500]
region = { ellipse = { center = [500, 2500], a = 400, b = 200, orientation_deg = 30 } }

[[robot]]
id = 3
start = [1500, 500]
region = { box = { min = [3000, 200], max = [3600, 800] } }

[[robot]]
id = 4
start = [2000, 500]
region = { polygon = { vertices = [[1800, 2000], [2200, 2000], [2000, 2400]] } }

[graph]
shape = "chain"
"#;

/// `GOOD` with `old` (which must occur exactly once) replaced by `new`.
fn with(old: &str, new: &str) -> String {
    with_in(GOOD, old, new)
}

fn with_in(text: &str, old: &str, new: &str) -> String {
    assert_eq!(text.matches(old).count(), 1, "`{old}` must occur once");
    text.replacen(old, new, 1)
}

/// Asserts that the error has a diagnostic at `at` whose message contains every
/// fragment, and that its headline is `test.toml:line:col: ...`.
fn expect(e: &TopologyError, at: (usize, usize), fragments: &[&str]) {
    let found = e
        .diagnostics
        .iter()
        .find(|d| (d.line, d.column) == at && fragments.iter().all(|f| d.message.contains(f)));
    assert!(
        found.is_some(),
        "no diagnostic at {}:{} containing {fragments:?}; got:\n{e}",
        at.0,
        at.1
    );
    let d = found.unwrap();
    assert_eq!(d.file, "test.toml");
    assert!(d
        .headline()
        .starts_with(&format!("test.toml:{}:{}: ", at.0, at.1)));
}

/// The file has exactly one problem, at the first occurrence of `needle` (in the bad
/// text), and it says all of `fragments`.
fn only(text: &str, needle: &str, fragments: &[&str]) {
    let e = bad(text);
    assert_eq!(e.diagnostics.len(), 1, "expected one problem, got:\n{e}");
    expect(&e, pos(text, needle), fragments);
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
}

// ---------------------------------------------------------------- bad files

#[test]
fn base_file_is_good() {
    let t = ok(GOOD);
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
}

#[test]
fn unknown_top_level_key_suggests_the_right_one() {
    let text = with("seed = 3", "sede = 3");
    only(
        &text,
        "sede",
        &["unknown key `sede`", "did you mean `seed`?"],
    );
}

#[test]
fn unknown_key_in_a_table_names_it_and_its_table() {
    let text = with("duration = 60\n", "duration = 60\ncontrol_perod = 0.02\n");
    only(
        &text,
        "control_perod",
        &[
            "unknown key `control_perod` in [time]",
            "did you mean `control_period`?",
        ],
    );
}

#[test]
fn unknown_key_in_a_region_is_found_with_its_position() {
    let text = with("radius = 300 }", "radius = 300, radius_mm = 3 }");
    only(
        &text,
        "radius_mm",
        &["robot 1: ", "unknown key `radius_mm`"],
    );
}

#[test]
fn unknown_key_without_a_near_match_lists_the_keys() {
    let text = with("[algorithm]", "[camera]\nbanana = 1\n\n[algorithm]");
    only(
        &text,
        "banana",
        &[
            "unknown key `banana` in [camera]",
            "`height`",
            "`lights_off`",
        ],
    );
}

#[test]
fn wrong_type_says_what_was_expected_and_what_was_found() {
    let text = with("duration = 60", "duration = \"sixty\"");
    only(
        &text,
        "\"sixty\"",
        &["time.duration must be a number", "string \"sixty\""],
    );
    let text = with("start = [500, 500]", "start = [500, \"a\"]");
    only(&text, "\"a\"", &["robot 1: start[1] must be a number"]);
    let text = with("start = [500, 500]", "start = [500, 500, 7]");
    only(
        &text,
        "[500, 500, 7]",
        &[
            "robot 1: start must be an array of exactly two values",
            "got 3",
        ],
    );
}

#[test]
fn missing_required_keys_point_at_the_table_that_lacks_them() {
    let text = with("duration = 60\n", "");
    only(&text, "[time]", &["time: missing `duration`"]);

    let text = with(
        "region = { box = { min = [3000, 200], max = [3600, 800] } }\n",
        "",
    );
    let e = bad(&text);
    assert_eq!(e.diagnostics.len(), 1, "{e}");
    // The third [[robot]] header.
    let third = text.match_indices("[[robot]]").nth(2).unwrap().0;
    let line = text[..third].matches('\n').count() + 1;
    expect(&e, (line, 1), &["robot 3: missing `region`"]);

    let text = with("id = 2\n", "");
    let e = bad(&text);
    let second = text.match_indices("[[robot]]").nth(1).unwrap().0;
    let line = text[..second].matches('\n').count() + 1;
    expect(&e, (line, 1), &["[[robot]] #2: missing `id`"]);

    // A region shape without its radius: the inline table is pointed at.
    let text = with(", radius = 300 }", " }");
    only(&text, "{ center = [3000", &["missing key `radius`"]);

    // A whole table missing: the start of the file.
    let text = with(
        "[time]\nmode = \"lockstep\"\nduration = 60\nphysics_hz = 1000\n",
        "",
    );
    only(&text, "name", &["missing [time] table"]);
}

#[test]
fn empty_robot_list() {
    let start = GOOD.find("[[robot]]").unwrap();
    let end = GOOD.find("[graph]").unwrap();
    // Before any table: after one, `robot = []` would be a key of that table.
    let text = format!("robot = []\n{}{}", &GOOD[..start], &GOOD[end..]);
    only(&text, "[]", &["no robots"]);
    // No robot at all.
    let text = format!("{}{}", &GOOD[..start], &GOOD[end..]);
    only(&text, "name", &["no robots"]);
}

#[test]
fn single_brackets_for_a_robot_are_explained() {
    let start = GOOD.find("[[robot]]").unwrap();
    let end = GOOD.find("[graph]").unwrap();
    let text = format!(
        "{}[robot]\nid = 1\nstart = [500, 500]\nregion = {{ circle = {{ center = [0, 0], radius = 1 }} }}\n\n{}",
        &GOOD[..start],
        &GOOD[end..]
    );
    only(
        &text,
        "[robot]",
        &["array of tables", "[[robot]] (double brackets)"],
    );
}

#[test]
fn duplicate_id_points_at_the_second() {
    let text = with("id = 3", "id = 1");
    let e = bad(&text);
    assert_eq!(e.diagnostics.len(), 1, "{e}");
    let second = text.match_indices("id = 1").nth(1).unwrap().0;
    let line = text[..second].matches('\n').count() + 1;
    let first_line = pos(&text, "id = 1").0;
    expect(
        &e,
        (line, 6),
        &[
            "robot id 1 is used twice",
            &format!("first on line {first_line}"),
        ],
    );
}

#[test]
fn ids_must_fit_sixteen_bits_and_not_be_negative() {
    only(
        &with("id = 4", "id = 65536"),
        "65536",
        &["id must be 0 to 65535", "got 65536"],
    );
    only(&with("id = 4", "id = -1"), "-1", &["id must be 0 to 65535"]);
    // The largest id is fine.
    let t = ok(&with("id = 4", "id = 65535"));
    assert!(t.robot(65535).is_some());
}

#[test]
fn edges_and_star_centres_must_name_robots() {
    let text = with("shape = \"chain\"", "edges = [[1, 2], [2, 9]]");
    only(&text, "9]", &["names robot 9, which is not in the file"]);
    let text = with("shape = \"chain\"", "shape = \"star\"\ncenter = 7");
    only(&text, "7", &["graph.center names robot 7"]);
    let text = with("shape = \"chain\"", "shape = \"star\"");
    only(&text, "[graph]", &["a star needs `center"]);
}

#[test]
fn self_loop_edge() {
    let text = with("shape = \"chain\"", "edges = [[1, 2], [3, 3], [2, 1]]");
    only(&text, "[3, 3]", &["[3, 3] is a self-loop"]);
}

#[test]
fn radii_and_semi_axes_must_be_positive() {
    // The brief's example, exactly.
    let text = with("radius = 300", "radius = -200");
    let e = bad(&text);
    let (line, col) = pos(&text, "-200");
    assert_eq!(
        e.diagnostics[0].headline(),
        format!("test.toml:{line}:{col}: robot 1: radius must be positive, got -200 mm")
    );
    let shown = e.to_string();
    assert!(shown.contains("region = { circle = { center = [3000, 2500], radius = -200 } }"));
    assert!(
        shown.contains(&format!("{}^^^^", " ".repeat(col - 1))),
        "{shown}"
    );

    only(
        &with("b = 200", "b = 0"),
        "b = @0",
        &["robot 2: semi-axis b must be positive, got 0 mm"],
    );
    only(
        &with("radius = 300", "radius = 0.0"),
        "0.0",
        &["radius must be positive"],
    );
}

#[test]
fn nan_and_infinity_are_refused() {
    only(
        &with("alpha = 20", "alpha = nan"),
        "nan",
        &["algorithm.alpha must be a finite number, got nan mm/s"],
    );
    only(
        &with("start = [500, 500]", "start = [inf, 500]"),
        "inf",
        &["robot 1: start x must be a finite number"],
    );
    only(
        &with("duration = 60", "duration = -inf"),
        "-inf",
        &["time.duration must be a finite number"],
    );
}

#[test]
fn unknown_keywords_are_named_with_the_choices() {
    only(
        &with("units = \"mm\"", "units = \"cm\""),
        "\"cm\"",
        &["unknown unit \"cm\"", "\"m\", \"mm\" or \"in\""],
    );
    only(
        &with("law = \"scaled\"", "law = \"zone_offset\""),
        "\"zone_offset\"",
        &["unknown law", "did you mean \"zone-offset\"?"],
    );
    only(
        &with("shape = \"chain\"", "shape = \"tree\""),
        "\"tree\"",
        &["unknown graph shape \"tree\"", "\"disk\""],
    );
    only(
        &with("beta = 0.1", "beta = 0.1\nzone_offset = \"offset_points\""),
        "\"offset_points\"",
        &[
            "unknown zone offset reading",
            "did you mean \"offset-points\"?",
        ],
    );
    only(
        &with("[time]", "[time]\nneighbour_poses = \"same\""),
        "\"same\"",
        &[
            "unknown neighbour pose timing \"same\"",
            "\"previous-step\"",
        ],
    );
    only(
        &with("mode = \"lockstep\"", "mode = \"fast\""),
        "\"fast\"",
        &["unknown time mode \"fast\""],
    );
    only(
        &with("kind = \"create\"", "kind = \"roomba\""),
        "\"roomba\"",
        &["unknown robot kind \"roomba\""],
    );
    only(
        &with("region = { circle =", "region = { square ="),
        "square",
        &["unknown region shape `square`", "`circle`"],
    );
}

#[test]
fn beta_is_checked_against_the_law() {
    only(
        &with("beta = 0.1", "beta = 1.5"),
        "1.5",
        &["algorithm.beta must be in (0, 1]"],
    );
    only(
        &with("beta = 0.1", "beta = 0"),
        "beta = @0",
        &["algorithm.beta must be positive"],
    );
    let principal = with("law = \"scaled\"", "law = \"principal\"");
    only(
        &principal,
        "0.1",
        &["beta must be 1 for the principal law", "law = \"scaled\""],
    );
    let t = ok(&with_in(&principal, "beta = 0.1\n", ""));
    assert_eq!(t.algorithm.beta_per_s, 1.0);
    let t = ok(&with_in(&principal, "beta = 0.1", "beta = 1"));
    assert_eq!(t.algorithm.law, Law::Principal);
    only(
        &with("beta = 0.1\n", ""),
        "[algorithm]",
        &["missing `beta`", "scaled"],
    );
}

#[test]
fn start_must_keep_the_body_inside_the_field() {
    // 100 mm from the wall with a 170 mm body: outside.
    only(
        &with("start = [500, 500]", "start = [100, 500]"),
        "[100, 500]",
        &[
            "robot 1: start [100, 500] mm is not inside the field",
            "radius 170 mm",
            "[0, 4000] x [0, 3000] mm",
        ],
    );
    // Exactly touching the wall: inside.
    ok(&with("start = [500, 500]", "start = [170, 500]"));
    // Ideal robots are points: right at the wall is inside, beyond it is not.
    let ideal = with("kind = \"create\"", "kind = \"ideal\"");
    ok(&with_in(&ideal, "start = [500, 500]", "start = [0, 500]"));
    only(
        &with_in(&ideal, "start = [500, 500]", "start = [-1, 500]"),
        "[-1, 500]",
        &["not inside the field"],
    );
}

#[test]
fn robots_must_not_overlap_at_the_start() {
    // 300 mm apart, bodies need 340 mm.
    let text = with("start = [1000, 500]", "start = [800, 500]");
    only(
        &text,
        "[800, 500]",
        &[
            "robot 2: starts overlapping robot 1",
            "300 mm apart",
            "340 mm",
        ],
    );
    // A smaller body per robot makes room.
    let text = with_in(&text, "id = 2\n", "id = 2\nmodel = { body_radius = 120 }\n");
    ok(&text);
}

#[test]
fn polygons_must_be_convex_and_counter_clockwise() {
    let cw = with(
        "[[1800, 2000], [2200, 2000], [2000, 2400]]",
        "[[1800, 2000], [2000, 2400], [2200, 2000]]",
    );
    only(&cw, "[[1800", &["robot 4: ", "clockwise", "reverse"]);
    let dent = with(
        "[[1800, 2000], [2200, 2000], [2000, 2400]]",
        "[[1800, 2000], [2200, 2000], [2000, 2100], [2000, 2400]]",
    );
    only(
        &dent,
        "[[1800",
        &["robot 4: the polygon is not convex (at vertex 3)"],
    );
    let two = with(
        "[[1800, 2000], [2200, 2000], [2000, 2400]]",
        "[[1800, 2000], [2200, 2000]]",
    );
    only(&two, "[[1800", &["at least 3 vertices, got 2"]);
}

#[test]
fn box_min_must_be_below_max() {
    only(
        &with("max = [3600, 800]", "max = [3600, 100]"),
        "[3600, 100]",
        &["robot 3: box max must be greater than min"],
    );
}

#[test]
fn physics_rate_and_duration_limits() {
    only(
        &with("physics_hz = 1000", "physics_hz = 400"),
        "400",
        &["time.physics_hz must be at least 500, got 400 Hz"],
    );
    only(
        &with("duration = 60", "duration = 0"),
        "duration = @0",
        &["time.duration must be positive, got 0 s"],
    );
    only(
        &with("duration = 60", "duration = -5"),
        "-5",
        &["time.duration must be positive"],
    );
}

// ---------------------------------------------------------------- ranges

/// `GOOD` with `[camera]` holding `keys`.
fn with_camera(keys: &str) -> String {
    with("[algorithm]", &format!("[camera]\n{keys}\n\n[algorithm]"))
}

#[test]
fn an_absurd_field_size_is_refused_with_both_sides() {
    // The issue's example: robots that never move and an error of 0.0000 m.
    let text = with("size = [4000, 3000]", "size = [1e308, 1e308]");
    let e = bad(&text);
    assert_eq!(e.diagnostics.len(), 2, "{e}");
    expect(
        &e,
        pos(&text, "1e308"),
        &[
            "field width must be at most 1e9 mm (1000 km",
            "got 1e308 mm",
        ],
    );
    expect(
        &e,
        pos(&text, "1e308]"),
        &["field height must be at most 1e9 mm"],
    );
    // Metres: the bound is shown in the file's unit.
    let text = with("units = \"mm\"", "units = \"m\"");
    let text = with_in(&text, "size = [4000, 3000]", "size = [2e6, 3000]");
    let e = bad(&text);
    expect(
        &e,
        pos(&text, "2e6"),
        &["field width must be at most 1e6 m"],
    );
}

#[test]
fn absurd_times_are_refused() {
    only(
        &with("duration = 60", "duration = 1e308"),
        "1e308",
        &[
            "time.duration must be at most 1e9 s (about 31.7 years",
            "got 1e308 s",
        ],
    );
    only(
        &with("duration = 60", "duration = 0.001"),
        "0.001",
        &["time.duration must be at least one control period (0.015 s)"],
    );
    only(
        &with("physics_hz = 1000", "physics_hz = 1e7"),
        "1e7",
        &["time.physics_hz must be at most 1e6", "got 1e7 Hz"],
    );
    only(
        &with("duration = 60", "duration = 60\ncontrol_period = 11"),
        "11",
        &["time.control_period must be at most 10 s", "got 11 s"],
    );
    only(
        &with("duration = 60", "duration = 60\nlockstep_timeout = 1e300"),
        "1e300",
        &[
            "time.lockstep_timeout must be at most 3600 s",
            "got 1e300 s",
        ],
    );
    only(
        &with("duration = 60", "duration = 60\nlockstep_timeout = 0.0001"),
        "0.0001",
        &["time.lockstep_timeout must be at least 0.001 s"],
    );
    let text = with("mode = \"lockstep\"", "mode = \"realtime\"\nrate = 1e-9");
    only(
        &text,
        "1e-9",
        &["time.rate must be at least 0.001, got 1e-9"],
    );
    let text = with("mode = \"lockstep\"", "mode = \"realtime\"\nrate = 5000");
    only(&text, "5000", &["time.rate must be at most 1000"]);
    // The other times of the file: delays, latencies, lights, restarts.
    only(
        &with_camera("lights_off = [[0, 1e300]]"),
        "1e300",
        &["camera.lights_off end must be at most 1e9 s"],
    );
    only(
        &with_camera("latency = 1e10"),
        "1e10",
        &["camera.latency must be at most 1e9 s"],
    );
    only(
        &with(
            "kind = \"create\"",
            "kind = \"create\"\nradio = { delay = 1e12 }",
        ),
        "1e12",
        &["robot_model.radio.delay must be at most 1e9 s"],
    );
    let text = format!("{GOOD}\n[supervision]\nbackoff = {{ max = 1e300 }}\n");
    only(
        &text,
        "1e300",
        &["supervision.backoff.max must be at most 1e9 s"],
    );
    let text = format!("{GOOD}\n[supervision]\nintensity = {{ within = 1e300 }}\n");
    only(
        &text,
        "1e300",
        &["supervision.intensity.within must be at most 1e9 s"],
    );
}

#[test]
fn a_derived_control_period_is_checked_where_it_is_written() {
    // No control_period in [time]: the model's command period is the control period.
    let text = with(
        "kind = \"create\"",
        "kind = \"create\"\ncommand_period = 0.0001",
    );
    only(
        &text,
        "0.0001",
        &[
            "time.control_period (by default the robot model's command_period) must not be shorter than one physics step (1/1000 s)",
            "got 0.0001 s",
        ],
    );
    // With a control period of its own, the command period is checked on its own.
    let text = with_in(
        &text,
        "duration = 60",
        "duration = 60\ncontrol_period = 0.015",
    );
    only(
        &text,
        "0.0001",
        &["robot_model.command_period must not be shorter than one physics step (1/1000 s)"],
    );
    let text = with("id = 2\n", "id = 2\nmodel = { command_period = 0.0002 }\n");
    only(
        &text,
        "0.0002",
        &["robot 2: model.command_period must not be shorter than one physics step"],
    );
    only(
        &with(
            "kind = \"create\"",
            "kind = \"create\"\ncommand_period = 60",
        ),
        "command_period = @60",
        &["robot_model.command_period must be at most 10 s"],
    );
}

#[test]
fn lengths_have_a_floor_and_coordinates_a_range() {
    only(
        &with("radius = 300", "radius = 1e-300"),
        "1e-300",
        &["robot 1: radius must be at least 0.001 mm (a micrometre), got 1e-300 mm"],
    );
    only(
        &with("start = [500, 500]", "start = [-1e10, 500]"),
        "-1e10",
        &["robot 1: start x must be at least -1e9 mm"],
    );
    // A body radius may be 0, but not nearly 0.
    only(
        &with("kind = \"create\"", "kind = \"create\"\nbody_radius = 1e-9"),
        "1e-9",
        &["robot_model.body_radius must be 0 or at least 0.001 mm"],
    );
    // A coordinate near 0 is fine.
    ok(&with("center = [3000, 2500]", "center = [3000, 1e-300]"));
    only(
        &with("shape = \"chain\"", "shape = \"disk\"\nradius = 1e20"),
        "1e20",
        &["graph.radius must be at most 1e9 mm"],
    );
}

#[test]
fn speeds_angles_and_pixels_have_ranges() {
    only(
        &with("alpha = 20", "alpha = 1e6"),
        "1e6",
        &[
            "algorithm.alpha must be at most 100000 mm/s (360 km/h",
            "got 1e6 mm/s",
        ],
    );
    only(
        &with(
            "kind = \"create\"",
            "kind = \"create\"\nmax_wheel_accel = 1e12",
        ),
        "1e12",
        &["robot_model.max_wheel_accel must be at most 1e7 mm/s^2 (about a thousand g)"],
    );
    only(
        &with("heading_deg = 90", "heading_deg = 1e300"),
        "1e300",
        &["robot 1: heading_deg must be at most 360 deg (one turn)"],
    );
    only(
        &with("orientation_deg = 30", "orientation_deg = -720"),
        "-720",
        &["robot 2: orientation_deg must be at least -360 deg"],
    );
    only(
        &with_camera("pixel_noise_px = 1e9"),
        "1e9",
        &["camera.pixel_noise_px must be at most 1e7 px"],
    );
    only(
        &with_camera("focal_px = [1400, 1e300]"),
        "1e300",
        &["camera.focal_px fy must be at most 1e7 px"],
    );
    only(
        &with_camera("distortion = [0.1, 1e5, 0, 0, 0]"),
        "1e5",
        &["camera.distortion coefficient must be between -100 and 100"],
    );
    only(
        &with_camera("frame_rate_hz = 5000"),
        "5000",
        &["camera.frame_rate_hz must be at most time.physics_hz (1000 Hz)"],
    );
}

#[test]
fn encoders_must_not_wrap_within_a_control_period() {
    only(
        &with(
            "kind = \"create\"",
            "kind = \"create\"\ncounts_per_rev = 1e7",
        ),
        "1e7",
        &["robot_model.counts_per_rev must be at most 1e6"],
    );
    only(
        &with("kind = \"create\"", "kind = \"create\"\nencoder_noise = 2"),
        "encoder_noise = @2",
        &["robot_model.encoder_noise must be between 0 and 1"],
    );
    // 1e6 counts a revolution of a 72 mm wheel at 500 mm/s: 33 157 counts in 15 ms.
    let text = with(
        "kind = \"create\"",
        "kind = \"create\"\ncounts_per_rev = 1e6",
    );
    only(
        &text,
        "1e6",
        &[
            "the wheel encoders would wrap",
            "33157 counts in a control period (0.015 s)",
        ],
    );
    // One robot's own faster wheels: said at that robot, once.
    let text = with(
        "id = 3\n",
        "id = 3\nmodel = { max_wheel_speed = 50000, counts_per_rev = 20000 }\n",
    );
    only(
        &text,
        "max_wheel_speed = @50000",
        &["robot 3: the wheel encoders would wrap"],
    );
    // Ideal robots have no encoders to wrap.
    ok(&with(
        "kind = \"create\"",
        "kind = \"ideal\"\ncounts_per_rev = 1e6",
    ));
}

/// Found by the fuzzer: 5e-324 mm is positive as written and 0 in metres; the wheel
/// base then divided by zero in every turn.
#[test]
fn a_positive_length_that_underflows_to_zero_in_metres_is_refused() {
    only(
        &with(
            "kind = \"create\"",
            "kind = \"create\"\nwheel_base = 5e-324",
        ),
        "5e-324",
        &["robot_model.wheel_base must be at least 0.001 mm (a micrometre), got 5e-324 mm"],
    );
    only(
        &with("radius = 300", "radius = 5e-324"),
        "5e-324",
        &["robot 1: radius must be at least 0.001 mm"],
    );
}

/// Found by the fuzzer: 5e-324 in/s^2 is 0 m/s^2, which the world reads as no
/// acceleration limit at all, the opposite of what was written.
#[test]
fn a_positive_acceleration_that_underflows_to_no_limit_is_refused() {
    let text = with("units = \"mm\"", "units = \"in\"");
    only(
        &with_in(
            &text,
            "kind = \"create\"",
            "kind = \"create\"\nmax_wheel_accel = 5e-324",
        ),
        "5e-324",
        &["robot_model.max_wheel_accel must be at least 3.937008e-5 in/s^2 (a micrometre a second squared), got 5e-324 in/s^2"],
    );
    only(
        &with_in(&text, "alpha = 20", "alpha = 1e-320"),
        "1e-320",
        &["algorithm.alpha must be at least 3.937008e-5 in/s (a micrometre a second)"],
    );
}

/// Found by the fuzzer: a principal point a hair from the image's edge made the
/// camera's default height (the one that sees the whole field) infinite.
#[test]
fn a_default_camera_height_out_of_range_is_refused() {
    let text = with_camera("resolution = [2, 31]\nprincipal_px = [4e-301, 6]");
    only(
        &text,
        "[4e-301, 6]",
        &[
            "camera: the default height, which sees the whole field, would be 7.777778e306 mm, more than the 1e9 mm a length may be",
            "give camera.height",
            "move principal_px away from the image's edge",
        ],
    );
    // A camera given its height, or one that is off, need not see all of the field.
    ok(&with_camera(
        "resolution = [2, 31]\nprincipal_px = [4e-301, 6]\nheight = 3000",
    ));
    ok(&with_camera(
        "resolution = [2, 31]\nprincipal_px = [4e-301, 6]\nenabled = false",
    ));
    // The largest field is too big for the default lens: said at the field.
    let text = with("units = \"mm\"", "units = \"m\"");
    let text = with_in(
        &text,
        "size = [4000, 3000]",
        "min = [-1e6, 0]\nmax = [1e6, 3000]",
    );
    only(
        &text,
        "[field]",
        &["camera: the default height, which sees the whole field, would be 1944444.444444 m, more than the 1000000 m"],
    );
}

/// Found by the fuzzer: toml hands a date-time to serde as a table with a private key,
/// which the message named: "time: unknown field `$__toml_private_datetime`".
#[test]
fn a_date_time_where_a_table_is_expected_is_named_a_date_time() {
    let text = with("[time]\n", "time = 1979-05-27T07:32:00Z\n[clock]\n");
    let e = bad(&text);
    expect(
        &e,
        pos(&text, "1979"),
        &["time must be a table, got a date-time"],
    );
    assert!(!e.to_string().contains("$__"), "{e}");
    only(
        &with(
            "{ circle = { center = [3000, 2500], radius = 300 } }",
            "{ box = 1979-05-27 }",
        ),
        "1979",
        &["robot 1: region.box must be a table, got a date-time"],
    );
}

/// Found by the fuzzer: serde calls a table (and a date-time) a "map": "got map".
#[test]
fn a_table_or_a_date_time_where_a_value_is_expected_is_named_so() {
    only(
        &with("beta = 0.1", "beta = 1979-05-27T07:32:00Z"),
        "1979",
        &["algorithm.beta must be a number, got a date-time"],
    );
    only(
        &with("beta = 0.1", "beta = { a = 1 }"),
        "{ a",
        &["algorithm.beta must be a number, got a table"],
    );
    only(
        &with("start = [500, 500]", "start = [500, { x = 1 }]"),
        "{ x",
        &["robot 1: start[1] must be a number, got a table"],
    );
}

/// Found by the fuzzer: a table made by a dotted key or a header was named by the
/// table above it ("algorithm must be a number" for `alpha.x = 20`).
#[test]
fn a_table_made_by_a_dotted_key_is_named_by_its_whole_path() {
    only(
        &with("alpha = 20", "alpha.x = 20"),
        "alpha.x",
        &["algorithm.alpha must be a number, got a table"],
    );
    let text = with(
        "beta = 0.1\n",
        "beta = 0.1\n\n[algorithm.lookahead.box]\nmax = 1\n",
    );
    only(
        &text,
        "lookahead.box",
        &["algorithm.lookahead must be a number, got a table"],
    );
}

/// Found by the fuzzer: a literal beyond f64 (1e309) gave toml's own words,
/// "floating-point number overflowed".
#[test]
fn a_number_beyond_the_largest_float_is_refused_as_not_finite() {
    only(
        &with("alpha = 20", "alpha = 1e309"),
        "1e309",
        &["algorithm.alpha must be a finite number, got 1e309, beyond the largest a float holds"],
    );
}

/// Found by the fuzzer: toml's lexer takes `0x` as an integer, and its number parser
/// then says "integer number overflowed".
#[test]
fn a_hex_prefix_without_digits_is_refused_in_words() {
    only(
        &with("start = [500, 500]", "start = [0x, 500]"),
        "0x",
        &["robot 1: start[0] must be a number, got 0x, which is no 64-bit integer"],
    );
}

/// Found by the fuzzer: an integer beyond 64 bits gave serde's words, "invalid value:
/// integer `9223372036854775808`, expected i64".
#[test]
fn an_integer_beyond_64_bits_is_refused_in_words() {
    only(
        &with("id = 1\n", "id = 9223372036854775808\n"),
        "9223372036854775808",
        &[
            "id must be an integer of 64 bits at most",
            "got 9223372036854775808",
        ],
    );
}

/// A message quotes the file: a multi-line string, or a key with an escaped line break,
/// must not break the one-line headline.
#[test]
fn a_message_quoting_a_line_break_stays_on_one_line() {
    let text = with("name = \"base\"", "name = \"\"\"a\nb\"\"\"");
    let e = bad(&text);
    let d = e.first().unwrap();
    assert!(
        d.message.starts_with("name must be 1 to 100 letters"),
        "{e}"
    );
    assert!(
        !d.message.contains('\n') && d.message.contains("a\\nb"),
        "{e}"
    );
    let text = with("seed = 3", "seed = 3\n\"se\\ned\" = 4");
    let e = bad(&text);
    let d = e.first().unwrap();
    assert!(d.message.contains("unknown key `se\\ned`"), "{e}");
    let text = with("units = \"mm\"", "units = \"m\\nm\"");
    only(&text, "\"m\\nm\"", &["unknown unit \"m\\nm\""]);
}

/// Found by the fuzzer: a focal length of 5e-324 px put the camera's default height at
/// 0 m, on the floor.
#[test]
fn a_focal_length_under_a_pixel_is_refused() {
    only(
        &with_camera("focal_px = 5e-324"),
        "5e-324",
        &["camera.focal_px must be at least 1 px", "got 5e-324 px"],
    );
    only(
        &with_camera("focal_px = [1400, 0.5]"),
        "0.5",
        &["camera.focal_px fy must be at least 1 px"],
    );
    // A wide lens over a field of a micrometre would see it from below a micrometre.
    let text = with("units = \"mm\"", "units = \"m\"");
    let text = with_in(&text, "size = [4000, 3000]", "size = [1e-6, 1e-6]");
    let text = with_in(
        &text,
        "[algorithm]",
        "[camera]\nfocal_px = 1\n\n[algorithm]",
    );
    let e = bad(&text);
    expect(
        &e,
        pos(&text, "focal_px = @1"),
        &["camera: the default height, which sees the whole field, would be 9.259259e-10 m, less than the 0.000001 m a length must be"],
    );
}

#[test]
fn every_bound_is_itself_accepted() {
    // A 1000 km field in metres, a 1 um region, the longest run and the fastest
    // physics with the shortest period, a full turn, the fastest wheels.
    let text = GOOD
        .replace("units = \"mm\"", "units = \"m\"")
        .replace(
            "size = [4000, 3000]",
            "min = [-1e6, -1e6]\nsize = [1e6, 1e6]",
        )
        .replace("duration = 60", "duration = 1e9\ncontrol_period = 1e-6")
        .replace("physics_hz = 1000", "physics_hz = 1e6")
        .replace("alpha = 20", "alpha = 100")
        .replace("heading_deg = 90", "heading_deg = -360")
        .replace("radius = 300", "radius = 1e-6")
        .replace("start = [500, 500]", "start = [-5, -5]")
        .replace("start = [1000, 500]", "start = [-4, -5]")
        .replace("start = [1500, 500]", "start = [-3, -5]")
        .replace("start = [2000, 500]", "start = [-2, -5]")
        .replace("[algorithm]", "[camera]\nheight = 1e6\n\n[algorithm]");
    let t = ok(&text);
    assert_eq!(t.timing.duration_s, MAX_DURATION_S);
    assert_eq!(t.field.min.x, -MAX_LENGTH_M);
    assert_eq!(t.field.max.x, 0.0);
}

#[test]
fn syntax_errors_are_reported_with_their_position() {
    let text = with("seed = 3", "seed = = 3");
    let e = bad(&text);
    let (line, _) = pos(&text, "seed = = 3");
    assert!(
        e.diagnostics
            .iter()
            .all(|d| d.message.starts_with("TOML syntax")),
        "{e}"
    );
    assert_eq!(e.diagnostics[0].line, line, "{e}");
    // A key given twice.
    let text = with("seed = 3", "seed = 3\nseed = 4");
    let e = bad(&text);
    assert_eq!(e.diagnostics[0].line, pos(&text, "seed = 4").0, "{e}");
}

#[test]
fn many_problems_are_reported_together_in_file_order() {
    let text = with("seed = 3", "sede = 3");
    let text = with_in(&text, "duration = 60", "duration = -1");
    let text = with_in(&text, "radius = 300", "radius = -300");
    let text = with_in(&text, "b = 200", "b = -2");
    let text = with_in(&text, "shape = \"chain\"", "shape = \"chian\"");
    let e = bad(&text);
    let lines: Vec<usize> = e.diagnostics.iter().map(|d| d.line).collect();
    assert_eq!(
        lines,
        vec![
            pos(&text, "sede").0,
            pos(&text, "duration").0,
            pos(&text, "-300").0,
            pos(&text, "b = -2").0,
            pos(&text, "chian").0,
        ],
        "{e}"
    );
    assert!(e.to_string().ends_with("5 problems in the topology file"));
    // Two structural problems in different robots are both found.
    let text = with("heading_deg = 90", "heading_deg = \"north\"");
    let text = with_in(&text, "start = [2000, 500]", "strat = [2000, 500]");
    let e = bad(&text);
    expect(
        &e,
        pos(&text, "\"north\""),
        &["robot 1: heading_deg must be a number"],
    );
    expect(
        &e,
        pos(&text, "strat"),
        &["robot 4: unknown key `strat`", "did you mean `start`?"],
    );
}

#[test]
fn a_flood_of_errors_is_capped_and_counted() {
    let loops: Vec<String> = (0..300).map(|_| "[1, 1]".to_string()).collect();
    let text = with(
        "shape = \"chain\"",
        &format!("edges = [{}]", loops.join(", ")),
    );
    let e = bad(&text);
    assert_eq!(e.diagnostics.len(), swarm::topology::MAX_DIAGNOSTICS);
    assert_eq!(e.diagnostics.len() + e.suppressed, 300);
    assert!(e
        .diagnostics
        .iter()
        .all(|d| d.message.contains("self-loop")));
    // The 300-edge line is shown as an excerpt, with the caret on the right edge.
    let d = &e.diagnostics[99];
    assert!(d.source_line.chars().count() < 130, "{}", d.source_line);
    let under: String = d
        .source_line
        .chars()
        .skip(d.caret - 1)
        .take(d.width)
        .collect();
    assert_eq!(under, "[1, 1]");
    let shown = e.to_string();
    let tail = &shown[shown.len() - 200..];
    assert!(
        tail.ends_with("... and 200 more\n300 problems in the topology file"),
        "{tail}"
    );
}

#[test]
fn the_camera_is_checked() {
    let text = with("[algorithm]", "[camera]\nheight = -3\n\n[algorithm]");
    only(&text, "-3", &["camera.height must be positive, got -3 mm"]);
    let text = with(
        "[algorithm]",
        "[camera]\ndistortion = [0.1, 0.2]\n\n[algorithm]",
    );
    only(&text, "[0.1", &["[k1, k2, p1, p2, k3]", "got 2 values"]);
    let text = with("[algorithm]", "[camera]\nexposure = 0.1\n\n[algorithm]");
    only(
        &text,
        "exposure = @0.1",
        &["camera.exposure (0.1 s) must be shorter than a frame"],
    );
    let text = with(
        "[algorithm]",
        "[camera]\nlights_off = [[10, 5]]\n\n[algorithm]",
    );
    only(&text, "[10, 5]", &["must end after it starts"]);
}

#[test]
fn unreadable_files() {
    let e = load(std::path::Path::new("/no/such/dir/topology.toml")).unwrap_err();
    let d = &e.diagnostics[0];
    assert_eq!((d.line, d.column), (0, 0));
    assert!(d
        .headline()
        .starts_with("/no/such/dir/topology.toml: cannot read"));

    let dir = std::env::temp_dir().join(format!("swarm-topology-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("latin1.toml");
    std::fs::write(&path, b"name = \"ok\"\nunits = \"mm\" # caf\xe9\n").unwrap();
    let e = load(&path).unwrap_err();
    let d = &e.diagnostics[0];
    assert_eq!((d.line, d.column), (2, 19), "{e}");
    assert!(d.message.contains("not valid UTF-8"));
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------- good files

#[test]
fn millimetres_and_degrees_become_metres_and_radians() {
    let t = ok(GOOD);
    assert_eq!(t.name, "base");
    assert_eq!(t.seed, 3);
    assert_eq!(t.units, Unit::Mm);
    assert_eq!(t.field.min, Point2::new(0.0, 0.0));
    assert!(close(t.field.max.x, 4.0) && close(t.field.max.y, 3.0));
    let r1 = t.robot(1).unwrap();
    assert!(close(r1.start.x, 0.5) && close(r1.start.y, 0.5));
    assert!(close(r1.start_heading_rad, std::f64::consts::FRAC_PI_2));
    match &r1.region {
        Region::Circle { center, radius } => {
            assert!(close(center.x, 3.0) && close(center.y, 2.5) && close(*radius, 0.3));
        }
        other => panic!("{other:?}"),
    }
    match &t.robot(2).unwrap().region {
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => {
            assert!(close(center.x, 0.5) && close(*a, 0.4) && close(*b, 0.2));
            assert!(close(*orientation_rad, std::f64::consts::PI / 6.0));
        }
        other => panic!("{other:?}"),
    }
    match &t.robot(3).unwrap().region {
        Region::Box { min, max } => {
            assert!(
                close(min.x, 3.0) && close(min.y, 0.2) && close(max.x, 3.6) && close(max.y, 0.8)
            );
        }
        other => panic!("{other:?}"),
    }
    match &t.robot(4).unwrap().region {
        Region::Polygon { vertices } => {
            assert_eq!(vertices.len(), 3);
            assert!(close(vertices[2].x, 2.0) && close(vertices[2].y, 2.4));
        }
        other => panic!("{other:?}"),
    }
    assert!(close(t.algorithm.alpha_m_s, 0.02));
    assert!(close(t.algorithm.beta_per_s, 0.1));
    // Look-ahead defaults to the Create's body radius.
    assert!(close(t.algorithm.lookahead_m, 0.17));
    assert_eq!(t.algorithm.boundary_layer_m, None);
    // Defaults of [time].
    assert_eq!(t.timing.mode, Mode::Lockstep);
    assert_eq!(t.timing.duration_s, 60.0);
    assert_eq!(t.timing.control_period_s, 0.015);
    assert_eq!(t.timing.physics_hz, 1000.0);
    assert_eq!(t.timing.lockstep_timeout_s, 2.0);
    assert_eq!(t.timing.rate, 1.0);
    // Every robot has the Create's defaults, and the C600 looks at the field.
    for r in &t.robots {
        assert_eq!(r.params, RobotParams::create());
        assert_eq!(r.offset, Vector2::zeros());
    }
    assert_eq!(t.camera, CameraParams::logitech_c600(&t.field));
    assert_eq!(
        t.robots.iter().map(|r| r.id).collect::<Vec<_>>(),
        vec![1, 2, 3, 4]
    );
}

#[test]
fn inches_become_metres() {
    let text = with("units = \"mm\"", "units = \"in\"")
        .replace("size = [4000, 3000]", "size = [160, 120]")
        .replace("start = [500, 500]", "start = [10, 10]")
        .replace("start = [1000, 500]", "start = [30, 10]")
        .replace("start = [1500, 500]", "start = [50, 10]")
        .replace("start = [2000, 500]", "start = [70, 10]")
        .replace("[3000, 2500], radius = 300", "[100, 100], radius = 10");
    let t = ok(&text);
    assert!(close(t.field.max.x, 160.0 * 0.0254));
    assert!(close(t.robot(1).unwrap().start.x, 0.254));
    match &t.robot(1).unwrap().region {
        Region::Circle { radius, .. } => assert!(close(*radius, 0.254)),
        other => panic!("{other:?}"),
    }
    assert!(close(t.algorithm.alpha_m_s, 20.0 * 0.0254));
}

#[test]
fn overrides_apply_in_file_units_team_wide_then_per_robot() {
    let text = with(
        "kind = \"create\"",
        "kind = \"create\"\nmax_wheel_speed = 400\nmax_wheel_accel = 2000\nradio = { delay = 0.05 }\nencoder_noise = 0.02",
    );
    let text = with_in(
        &text,
        "id = 3\n",
        "id = 3\nmodel = { max_wheel_speed = 250, body_radius = 150, radio = { loss = 0.2 } }\n",
    );
    let t = ok(&text);
    let p1 = &t.robot(1).unwrap().params;
    assert!(close(p1.max_wheel_speed_m_s, 0.4));
    assert!(close(p1.max_wheel_accel_m_s2, 2.0));
    assert!(close(p1.radio.delay_s, 0.05));
    assert_eq!(p1.radio.loss, 0.01);
    assert_eq!(p1.encoder_noise, 0.02);
    let p3 = &t.robot(3).unwrap().params;
    assert!(close(p3.max_wheel_speed_m_s, 0.25));
    assert!(close(p3.body_radius_m, 0.15));
    assert_eq!(p3.radio.loss, 0.2);
    assert!(close(p3.radio.delay_s, 0.05), "team overrides stay");
    // Per-robot `kind` is refused.
    let text = with("id = 3\n", "id = 3\nmodel = { kind = \"ideal\" }\n");
    only(&text, "\"ideal\"", &["model.kind cannot be set per robot"]);
    // Bad overrides point at the value.
    only(
        &with("kind = \"create\"", "kind = \"create\"\nwheel_slip = 1.5"),
        "1.5",
        &["robot_model.wheel_slip must be between 0 and 1"],
    );
}

#[test]
fn ideal_robots_get_ideal_defaults_and_a_perfect_camera() {
    let text = with("kind = \"create\"", "kind = \"ideal\"");
    let t = ok(&text);
    let p = &t.robot(1).unwrap().params;
    assert_eq!(p.kind, RobotKind::Ideal);
    assert_eq!(p.body_radius_m, 0.0);
    assert_eq!(p.max_wheel_speed_m_s, f64::INFINITY);
    assert_eq!(p.max_wheel_accel_m_s2, f64::INFINITY);
    assert_eq!(p.encoder_noise, 0.0);
    assert_eq!(p.radio.delay_s, 0.0);
    assert!(p.counts_per_rev.is_finite() && p.wheel_diameter_m.is_finite());
    // Ideal: control period 0.01 s, and the robots take a command every control period.
    assert_eq!(t.timing.control_period_s, 0.01);
    assert_eq!(p.command_period_s, 0.01);
    assert_eq!(t.camera, CameraParams::perfect(&t.field, 0.01));
    assert_eq!(t.camera.frame_rate_hz, 100.0);
    assert_eq!(t.camera.latency_s, 0.0);
    // A [camera] table for ideal robots still starts from the perfect camera...
    let c = ok(&with_in(
        &text,
        "[algorithm]",
        "[camera]\nlights_off = [[5, 6]]\n\n[algorithm]",
    ))
    .camera;
    assert_eq!(
        (c.pixel_noise_px, c.lights_off.clone()),
        (0.0, vec![(5.0, 6.0)])
    );
    // ...unless told otherwise.
    let c = ok(&with_in(
        &text,
        "[algorithm]",
        "[camera]\nperfect = false\n\n[algorithm]",
    ))
    .camera;
    assert_eq!(c.pixel_noise_px, 0.5);
    // A given control period is the ideal robots' command period too.
    let t = ok(&with_in(
        &text,
        "duration = 60",
        "duration = 60\ncontrol_period = 0.002",
    ));
    assert_eq!(t.robot(2).unwrap().params.command_period_s, 0.002);
    assert_eq!(t.camera.frame_rate_hz, 500.0);
}

#[test]
fn camera_defaults_overrides_and_the_perfect_switch() {
    let t = ok(GOOD);
    let c = &t.camera;
    assert!(c.enabled);
    assert_eq!((c.width_px, c.height_px), (1600, 1200));
    assert_eq!((c.cx_px, c.cy_px), (800.0, 600.0));
    assert_eq!(c.position, Point2::new(2.0, 1.5));
    // The whole 4 x 3 m field is in view with the margin: 2 m * 1400 / (0.9 * 800) px.
    assert!(close(c.height_m, 2.0 * 1400.0 / (0.9 * 800.0)));
    assert!(close(c.tilt_roll_rad, 1f64.to_radians()));

    let text = with(
        "[algorithm]",
        "[camera]\nheight = 3000\nresolution = [800, 600]\nfocal_px = [700, 710]\ntilt_deg = [2, -1]\nmarker_size = 100\nlights_off = [[10, 12.5]]\n\n[algorithm]",
    );
    let c = ok(&text).camera;
    assert!(close(c.height_m, 3.0));
    assert_eq!((c.width_px, c.cx_px, c.cy_px), (800, 400.0, 300.0));
    assert_eq!((c.fx_px, c.fy_px), (700.0, 710.0));
    assert!(close(c.tilt_pitch_rad, -(1f64.to_radians())));
    assert!(close(c.marker_size_m, 0.1));
    assert_eq!(c.lights_off, vec![(10.0, 12.5)]);

    let text = with(
        "[algorithm]",
        "[camera]\nperfect = true\npixel_noise_px = 0.3\n\n[algorithm]",
    );
    let c = ok(&text).camera;
    assert_eq!(c.pixel_noise_px, 0.3, "an override on top of perfect");
    assert_eq!((c.latency_s, c.k1, c.tilt_roll_rad), (0.0, 0.0, 0.0));
    assert!(close(c.frame_rate_hz, 1.0 / 0.015));

    let text = with("[algorithm]", "[camera]\nenabled = false\n\n[algorithm]");
    assert!(!ok(&text).camera.enabled);
}

#[test]
fn field_forms() {
    let t = ok(&with(
        "size = [4000, 3000]",
        "min = [-100, -200]\nsize = [4000, 3000]",
    ));
    assert!(close(t.field.min.x, -0.1) && close(t.field.max.y, 2.8));
    let t = ok(&with(
        "size = [4000, 3000]",
        "min = [0, 0]\nmax = [4000, 3000]",
    ));
    assert!(close(t.field.max.x, 4.0));
    only(
        &with("size = [4000, 3000]", "max = [4000, 3000]"),
        "[field]",
        &["give `size"],
    );
    only(
        &with("size = [4000, 3000]", "size = [4000, -3]"),
        "-3",
        &["field height must be positive"],
    );
}

#[test]
fn timing_in_realtime_and_unused_keys() {
    let text = with(
        "mode = \"lockstep\"",
        "mode = \"realtime\"\nrate = 2.5\ncontrol_period = 0.03",
    );
    let t = ok(&text);
    assert_eq!(t.timing.mode, Mode::Realtime);
    assert_eq!(t.timing.rate, 2.5);
    assert_eq!(t.timing.control_period_s, 0.03);
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    let t = ok(&with(
        "mode = \"lockstep\"",
        "mode = \"lockstep\"\nrate = 2",
    ));
    assert_eq!(t.warnings.len(), 1);
    assert!(t.warnings[0].contains("time.rate applies only to realtime"));
    only(
        &with("duration = 60", "duration = 60\ncontrol_period = 0.0001"),
        "0.0001",
        &["shorter than one physics step"],
    );
}

#[test]
fn avoidance_parameters() {
    let text = with("law = \"scaled\"\nalpha = 20\nbeta = 0.1", "law = \"avoidance\"\nalpha = 100\nbeta = 0.1\nvision_radius = 2000\nsafe_distance = 1000\nboundary_layer = 5\nlookahead = 100");
    let a = ok(&text).algorithm;
    assert_eq!(a.law, Law::Avoidance);
    assert!(close(a.vision_radius_m, 2.0) && close(a.safe_distance_m, 1.0));
    assert_eq!(a.boundary_layer_m.map(|b| (b * 1e3).round()), Some(5.0));
    assert!(close(a.lookahead_m, 0.1));
    only(
        &with_in(&text, "safe_distance = 1000", "safe_distance = 2500"),
        "2500",
        &["must be less than vision_radius"],
    );
    only(
        &with_in(&text, "vision_radius = 2000\n", ""),
        "[algorithm]",
        &["needs `vision_radius`"],
    );
    // Given to another law: a warning, not an error.
    let t = ok(&with("beta = 0.1", "beta = 0.1\nvision_radius = 2000"));
    assert!(
        t.warnings
            .iter()
            .any(|w| w.contains("vision_radius is used only by the avoidance law")),
        "{:?}",
        t.warnings
    );
}

#[test]
fn zone_offsets_convert_and_warn_when_unused() {
    let text = with("law = \"scaled\"", "law = \"zone-offset\"");
    let text = with_in(&text, "id = 2\n", "id = 2\noffset = [20, -20]\n");
    let t = ok(&text);
    assert!(
        close(t.robot(2).unwrap().offset.x, 0.02) && close(t.robot(2).unwrap().offset.y, -0.02)
    );
    assert!(t.warnings.is_empty());
    let t = ok(&with("id = 2\n", "id = 2\noffset = [20, -20]\n"));
    assert_eq!(t.warnings.len(), 1);
    assert!(t.warnings[0].contains("offset is used only by the zone-offset law"));
}

// ---------------------------------------------------------------- graphs

fn edges_of(graph: &str) -> Vec<(u32, u32)> {
    ok(&with("shape = \"chain\"", graph)).graph.edges
}

#[test]
fn every_shape_gives_the_right_edges() {
    let both = |pairs: &[(u32, u32)]| {
        let mut v: Vec<(u32, u32)> = pairs.iter().flat_map(|&(a, b)| [(a, b), (b, a)]).collect();
        v.sort_unstable();
        v
    };
    assert_eq!(
        edges_of("shape = \"chain\""),
        both(&[(1, 2), (2, 3), (3, 4)])
    );
    assert_eq!(
        edges_of("shape = \"chain\"\ndirected = true"),
        vec![(1, 2), (2, 3), (3, 4)]
    );
    assert_eq!(
        edges_of("shape = \"ring\""),
        both(&[(1, 2), (2, 3), (3, 4), (4, 1)])
    );
    assert_eq!(
        edges_of("shape = \"ring\"\ndirected = true"),
        vec![(1, 2), (2, 3), (3, 4), (4, 1)]
    );
    assert_eq!(
        edges_of("shape = \"star\"\ncenter = 3"),
        both(&[(3, 1), (3, 2), (3, 4)])
    );
    assert_eq!(
        edges_of("shape = \"star\"\ncenter = 3\ndirected = true"),
        vec![(3, 1), (3, 2), (3, 4)]
    );
    let complete = edges_of("shape = \"complete\"");
    assert_eq!(complete.len(), 12);
    assert_eq!(
        complete,
        both(&[(1, 2), (1, 3), (1, 4), (2, 3), (2, 4), (3, 4)])
    );
    // Starts are 500 mm apart along a line: 600 mm links neighbours, 1000 mm also the next.
    assert_eq!(
        edges_of("shape = \"disk\"\nradius = 600"),
        both(&[(1, 2), (2, 3), (3, 4)])
    );
    assert_eq!(
        edges_of("shape = \"disk\"\nradius = 1000"),
        both(&[(1, 2), (1, 3), (2, 3), (2, 4), (3, 4)])
    );
    // Explicit edges are (from, to), directed unless told otherwise.
    assert_eq!(
        edges_of("edges = [[2, 1], [1, 2], [3, 2], [4, 3], [1, 4]]"),
        vec![(1, 2), (1, 4), (2, 1), (3, 2), (4, 3)]
    );
    assert_eq!(
        edges_of("edges = [[1, 2], [2, 3], [3, 4]]\ndirected = false"),
        both(&[(1, 2), (2, 3), (3, 4)])
    );
    // A chain goes by id, not by file order.
    let text = with("id = 1\n", "id = 9\n");
    assert_eq!(ok(&text).graph.in_neighbours(9), vec![4]);
}

#[test]
fn graph_keys_that_do_not_fit_the_shape() {
    only(
        &with("shape = \"chain\"", "shape = \"chain\"\ncenter = 1"),
        "center = @1",
        &["center applies only to shape = \"star\""],
    );
    only(
        &with("shape = \"chain\"", "shape = \"ring\"\nradius = 3"),
        "\nradius = @3",
        &["radius applies only to shape = \"disk\""],
    );
    only(
        &with("shape = \"chain\"", "shape = \"complete\"\ndirected = true"),
        "true",
        &["has no direction"],
    );
    only(
        &with("shape = \"chain\"", "shape = \"disk\""),
        "[graph]",
        &["needs `radius`"],
    );
    only(
        &with("shape = \"chain\"", "shape = \"chain\"\nedges = [[1, 2]]"),
        "[[1, 2]]",
        &["either `shape` or `edges`"],
    );
    only(
        &with("shape = \"chain\"", "directed = true"),
        "[graph]",
        &["missing `shape`"],
    );
}

fn warnings_of(graph: &str) -> Vec<String> {
    ok(&with("shape = \"chain\"", graph)).warnings
}

#[test]
fn no_spanning_tree_warns_at_the_graph_table() {
    let text = with(
        "shape = \"chain\"",
        "edges = [[1, 2], [2, 1], [3, 4], [4, 3]]",
    );
    let w = ok(&text).warnings;
    assert_eq!(w.len(), 1, "{w:?}");
    let (line, col) = pos(&text, "[graph]");
    assert!(
        w[0].starts_with(&format!(
            "test.toml:{line}:{col}: warning: the graph has no spanning tree"
        )),
        "{}",
        w[0]
    );
    assert!(w[0].contains("{1, 2}, {3, 4}"), "{}", w[0]);
    // A directed chain has a spanning tree (rooted at 1) and is unbalanced only at its ends.
    let w = warnings_of("shape = \"chain\"\ndirected = true");
    assert!(w.iter().all(|w| !w.contains("spanning tree")), "{w:?}");
    // Two robots heard by no one else's chain: 1 -> 2 <- 3 has no root.
    let w = warnings_of("edges = [[1, 2], [3, 2], [2, 4]]");
    assert!(
        w.iter()
            .any(|w| w.contains("no spanning tree") && w.contains("{1}, {3}")),
        "{w:?}"
    );
}

#[test]
fn unbalanced_directed_graphs_warn_with_weights() {
    // The four-robot graph of the thesis's figure 4.2 as the scenario file reads it.
    let w = warnings_of("edges = [[2, 1], [3, 1], [1, 2], [3, 2], [4, 3], [2, 4], [3, 4]]");
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("directed and unbalanced"), "{}", w[0]);
    assert!(w[0].contains("weighted sum"), "{}", w[0]);
    assert!(w[0].contains("left Perron eigenvector"), "{}", w[0]);
    assert!(
        w[0].contains("robot 1 hears 2 but is heard by 1"),
        "{}",
        w[0]
    );
    // A directed chain: robot 1 is the only root, so it carries all the weight.
    let w = warnings_of("shape = \"chain\"\ndirected = true");
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("1: 1, 2: 0, 3: 0, 4: 0"), "{}", w[0]);
    // Balanced graphs, directed or not, and every undirected shape: no warning.
    for g in [
        "shape = \"chain\"",
        "shape = \"ring\"\ndirected = true",
        "shape = \"star\"\ncenter = 2",
        "shape = \"complete\"",
        "shape = \"disk\"\nradius = 600",
        "edges = [[1, 2], [2, 3], [3, 1], [1, 4], [4, 1]]",
    ] {
        assert!(warnings_of(g).is_empty(), "{g}: {:?}", warnings_of(g));
    }
}

// ---------------------------------------------------------------- scenario files

#[test]
fn every_scenario_file_loads() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../topologies");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    for want in [
        "ideal-rendezvous.toml",
        "thesis-avoidance.toml",
        "thesis-circles.toml",
        "thesis-ellipses.toml",
        "thesis-zone-offset.toml",
    ] {
        assert!(names.iter().any(|p| p.ends_with(want)), "{want} missing");
    }
    for path in &names {
        let t = load(path).unwrap_or_else(|e| panic!("{e}"));
        let stem = path.file_stem().unwrap().to_str().unwrap();
        assert_eq!(t.name, stem, "the name matches the file");
        assert!(t.robots.len() >= 4);
        // Only the ellipses' graph is unbalanced (by design: the thesis's figure 4.2),
        // and only the load case's is in parts (by design: eight cells of four that
        // law 3.2 keeps apart; see its header).
        if stem == "thesis-ellipses" {
            assert_eq!(t.warnings.len(), 1, "{:?}", t.warnings);
        } else if stem == "load-32" {
            assert_eq!(t.warnings.len(), 1, "{:?}", t.warnings);
            assert!(
                t.warnings[0].contains("no spanning tree"),
                "{:?}",
                t.warnings
            );
        } else {
            assert!(t.warnings.is_empty(), "{stem}: {:?}", t.warnings);
        }
    }
}

#[test]
fn scenario_values() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../topologies");
    let t = load(&dir.join("ideal-rendezvous.toml")).unwrap();
    assert_eq!(t.algorithm.law, Law::Scaled);
    assert_eq!((t.algorithm.alpha_m_s, t.algorithm.beta_per_s), (1.0, 0.3));
    assert_eq!(t.timing.control_period_s, 0.0005);
    assert_eq!(t.timing.mode, Mode::Lockstep);
    assert_eq!(t.robots[0].params.kind, RobotKind::Ideal);
    assert_eq!(t.camera.pixel_noise_px, 0.0);

    let t = load(&dir.join("thesis-avoidance.toml")).unwrap();
    assert!(close(t.algorithm.alpha_m_s, 0.1) && close(t.algorithm.vision_radius_m, 2.0));
    assert!(close(t.algorithm.safe_distance_m, 1.0));

    let t = load(&dir.join("thesis-ellipses.toml")).unwrap();
    assert_eq!(
        t.graph.in_neighbours(1),
        vec![2, 3],
        "client 1 hears 1 (itself), 2 and 3, not 4"
    );
}

// ---------------------------------------------------------------- never panics

/// A few hand-made nasty inputs.
#[test]
fn nasty_inputs_do_not_panic() {
    let deep_arrays = format!("x = {}{}", "[".repeat(10_000), "]".repeat(10_000));
    let deep_tables = format!("x = {}{}", "{a = ".repeat(5_000), "}".repeat(5_000));
    let long_key = format!("{} = 1", "a.".repeat(5_000) + "b");
    for text in [
        "",
        "\u{feff}",
        "\0",
        "[[robot]]\n[[robot]]\n[robot]",
        "robot = 1",
        "robot = [1, 2]",
        "units = 5\n[field]\nsize = 3",
        "graph = { edges = [[1, 2, 3]] }",
        "time = { duration = 1e400 }",
        "seed = 99999999999999999999999",
        "[camera]\nfocal_px = {a = 1}",
        deep_arrays.as_str(),
        deep_tables.as_str(),
        long_key.as_str(),
    ] {
        let _ = parse(text, "nasty.toml");
    }
}

/// Edits of the good file: each replaces a random range by a random piece of text
/// chosen to produce near-misses (numbers, keywords, brackets, quotes).
fn mutate(text: &str, edits: &[(usize, usize, usize)]) -> String {
    const PIECES: &[&str] = &[
        "",
        "0",
        "-1",
        "nan",
        "inf",
        "1e308",
        "\"",
        "[",
        "]",
        "{",
        "}",
        ",",
        "=",
        "\n",
        "[[robot]]\n",
        "id = 1\n",
        "\"ideal\"",
        "[graph]\n",
        "1.5",
        "-0.0",
        "true",
        "é",
        "#",
        "'",
        "radius",
        "[[1, 1]]",
        "9999999999",
    ];
    let mut s: Vec<char> = text.chars().collect();
    for &(at, len, piece) in edits {
        let at = at % (s.len() + 1);
        let end = (at + len % 8).min(s.len());
        let piece: Vec<char> = PIECES[piece % PIECES.len()].chars().collect();
        s.splice(at..end, piece);
    }
    s.into_iter().collect()
}

/// Line edits of the good file that keep it valid TOML more often than not, to reach
/// the checks behind the parser: replace a value, delete or repeat a line.
fn mutate_lines(text: &str, edits: &[(usize, usize, usize)]) -> String {
    const VALUES: &[&str] = &[
        "0",
        "-1",
        "1",
        "2",
        "3",
        "65536",
        "nan",
        "-inf",
        "1e300",
        "0.5",
        "\"chain\"",
        "\"ideal\"",
        "\"x\"",
        "true",
        "[]",
        "[0, 0]",
        "[1, 1]",
        "[-5, 5]",
        "[[1, 2], [2, 1]]",
        "[[1, 1]]",
        "{}",
        "{ circle = { center = [0, 0], radius = 1 } }",
        "{ box = { min = [1, 1], max = [0, 0] } }",
        "{ polygon = { vertices = [[0, 0], [0, 1], [1, 0]] } }",
        "1979-05-27",
    ];
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for &(line, op, value) in edits {
        if lines.is_empty() {
            break;
        }
        let i = line % lines.len();
        match op % 4 {
            0 | 1 => {
                if let Some((key, _)) = lines[i].split_once(" = ") {
                    lines[i] = format!("{key} = {}", VALUES[value % VALUES.len()]);
                }
            }
            2 => {
                lines.remove(i);
            }
            _ => {
                let copy = lines[i].clone();
                lines.insert(value % (lines.len() + 1), copy);
            }
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn mutated_good_files_never_panic(edits in prop::collection::vec((any::<usize>(), any::<usize>(), any::<usize>()), 1..6)) {
        let text = mutate(GOOD, &edits);
        match parse(&text, "m.toml") {
            Ok(t) => prop_assert!(!t.robots.is_empty()),
            Err(e) => {
                prop_assert!(!e.diagnostics.is_empty());
                for d in &e.diagnostics {
                    prop_assert!(d.line >= 1 && d.column >= 1, "{}", d);
                    prop_assert!(d.line <= text.lines().count().max(1) + 1, "{}", d);
                }
                let _ = e.to_string();
            }
        }
    }

    #[test]
    fn line_edits_of_good_files_never_panic(edits in prop::collection::vec((any::<usize>(), any::<usize>(), any::<usize>()), 1..5)) {
        let text = mutate_lines(GOOD, &edits);
        if let Err(e) = parse(&text, "m.toml") {
            prop_assert!(!e.diagnostics.is_empty());
            for d in &e.diagnostics {
                prop_assert!(d.line >= 1 && d.column >= 1, "{}", d);
            }
            let _ = e.to_string();
        }
    }

    #[test]
    fn random_text_never_panics(text in "\\PC{0,300}") {
        let _ = parse(&text, "r.toml");
    }

    #[test]
    fn random_toml_shaped_text_never_panics(text in "([a-z_\\[\\]{}=,.\"0-9 -]{0,20}\n){0,20}") {
        let _ = parse(&text, "r.toml");
    }
}

#[test]
fn zone_offset_reading_and_neighbour_timing_are_read() {
    let t = ok(&with(
        "law = \"scaled\"\nalpha = 20\nbeta = 0.1",
        "law = \"zone-offset\"\nalpha = 20\nbeta = 0.1\nzone_offset = \"offset-points\"",
    ));
    assert_eq!(
        t.algorithm.zone_offset,
        swarm::topology::ZoneOffset::OffsetPoints
    );
    // Creates default to the lab's timing, ideal robots to the synchronous law.
    assert_eq!(t.timing.neighbour_lag_steps, 1);
    let t = ok(&with("[time]", "[time]\nneighbour_poses = \"same-step\""));
    assert_eq!(
        t.algorithm.zone_offset,
        swarm::topology::ZoneOffset::AsPrinted
    );
    assert_eq!(t.timing.neighbour_lag_steps, 0);
    let t = ok(&with("kind = \"create\"", "kind = \"ideal\""));
    assert_eq!(t.timing.neighbour_lag_steps, 0);
}
