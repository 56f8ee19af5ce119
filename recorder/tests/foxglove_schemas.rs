//! The Foxglove views of every real topology, validated against Foxglove's JSON
//! schemas as npm publishes them (`@foxglove/schemas`, with ajv), not against the
//! copies vendored in `recorder/assets`, which are checked to be byte for byte the
//! published ones. The packages are installed, pinned, once under the target
//! directory; without node or npm the tests fail, they do not skip.

use nalgebra::{Point2, Vector2};
use recorder::foxglove::{self, Level, Views, SCHEMAS};
use serde::Serialize;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use swarm::geometry::Region;
use swarm::msg::{Header, PoseMsg, RobotTruth, WorldStateHeader, SENDER_WORLD};
use swarm::topology::Topology;

use e2e::foxglove_npm::PACKAGES;

/// Runs the validator script in `mode` with `args`, `input` on its stdin.
fn node(mode: &str, args: &[String], input: &str) -> Value {
    e2e::foxglove_npm::node(Path::new(env!("CARGO_TARGET_TMPDIR")), mode, args, input)
}

/// Messages to validate, each under its schema's name.
#[derive(Default)]
struct Batch(Vec<(String, Value)>);

impl Batch {
    fn add<T: Serialize>(&mut self, schema: &foxglove::Schema, message: &T) {
        self.0.push((
            schema.name.to_string(),
            serde_json::to_value(message).unwrap(),
        ));
    }
}

/// Validates `batch`; the failures, by index in the batch, with their errors.
fn validate(batch: &Batch) -> Vec<(usize, Value)> {
    let own = [Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/swarm/Figures.json")];
    let own: Vec<String> = own.iter().map(|p| p.display().to_string()).collect();
    let input: String = batch
        .0
        .iter()
        .map(|(schema, message)| json!({"schema": schema, "message": message}).to_string() + "\n")
        .collect();
    let r = node("validate", &own, &input);
    assert_eq!(
        r["validated"],
        batch.0.len(),
        "validated all that was sent: {r}"
    );
    r["failures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| (f["line"].as_u64().unwrap() as usize, f.clone()))
        .collect()
}

fn topologies() -> Vec<(String, Topology)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../topologies");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "the topologies in {}", dir.display());
    files
        .iter()
        .map(|f| {
            let t = swarm::topology::load(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            (f.display().to_string(), t)
        })
        .collect()
}

/// The real topologies have discs and ellipses only: one with every region a box or
/// a convex polygon about its centroid, and no camera, draws the other shapes too.
fn boxes_and_polygons(t: &Topology) -> Topology {
    let mut t = t.clone();
    for (i, r) in t.robots.iter_mut().enumerate() {
        let c = r.region.centroid();
        r.region = if i % 2 == 0 {
            Region::Box {
                min: c - Vector2::new(0.3, 0.2),
                max: c + Vector2::new(0.3, 0.2),
            }
        } else {
            let v = |a: f64| c + Vector2::new(0.3 * a.cos(), 0.25 * a.sin());
            Region::Polygon {
                vertices: (0..5).map(|k| v(k as f64 * 1.2566)).collect(),
            }
        };
        assert_eq!(r.region.validate(), Ok(()));
    }
    t.camera.enabled = false;
    t
}

/// A few states of the team: at the starts, half-way to the regions, at the regions,
/// one bumper pressed, and in the last one a robot whose pose is not a number.
fn states(t: &Topology) -> Vec<(WorldStateHeader, Vec<RobotTruth>)> {
    (0..3u64)
        .map(|k| {
            let s = k as f64 / 2.0;
            let robots = t
                .robots
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let at = r.start + (r.region.centroid() - r.start) * s;
                    RobotTruth {
                        id: r.id,
                        bumper: u32::from(k == 1 && i == 0),
                        x_m: if k == 2 && i == 1 { f64::NAN } else { at.x },
                        y_m: at.y,
                        heading_rad: r.start_heading_rad + s,
                        v_m_s: 0.2,
                        omega_rad_s: 0.1,
                        ..Default::default()
                    }
                })
                .collect();
            let header = WorldStateHeader {
                header: Header::new(k, k * 1_500_000_007, SENDER_WORLD),
                contacts: k,
                min_separation_m: if k == 0 { f64::INFINITY } else { 0.42 },
                ..Default::default()
            };
            (header, robots)
        })
        .collect()
}

/// Every view of a run of `t`, checked for what the schema cannot say.
fn views_of(t: &Topology, batch: &mut Batch) {
    let views = Views::new(t);
    let fixed = views.fixed_scene(0);
    let footprint = foxglove::camera_footprint(&t.camera).is_some();
    assert_eq!(t.camera.enabled, footprint, "{}: the camera's view", t.name);
    let ids: Vec<&str> = fixed.entities.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids.len(),
        2 + t.robots.len() + usize::from(footprint),
        "{ids:?}"
    );
    assert!(
        ids.contains(&"field") && ids.contains(&"optimum"),
        "{ids:?}"
    );
    batch.add(&foxglove::SCENE_UPDATE, &fixed);
    for (state, robots) in states(t) {
        let finite = robots.iter().filter(|r| r.x_m.is_finite()).count();
        let scene = views.robots_scene(&state, &robots);
        assert_eq!(scene.entities.len(), finite, "{}", t.name);
        batch.add(&foxglove::SCENE_UPDATE, &scene);
        let figures = views.figures(&state, &robots);
        assert_eq!(figures.robots as usize, finite);
        assert!(figures.team_mean_to_optimum_m.is_some());
        batch.add(&foxglove::FIGURES, &figures);
        for r in &robots {
            let truth = foxglove::truth(state.header.sim_time_ns, r);
            assert_eq!(truth.is_some(), r.x_m.is_finite());
            if let Some(truth) = truth {
                batch.add(&foxglove::POSES_IN_FRAME, &truth);
            }
            let mut estimate = PoseMsg {
                header: Header::new(state.header.seq, state.header.sim_time_ns + 1, r.id),
                x_m: r.x_m + 0.01,
                y_m: r.y_m - 0.02,
                heading_rad: r.heading_rad + 0.03,
                since_fix_s: 0.1,
                valid: 1,
                reserved: 0,
            };
            if let Some(e) = foxglove::estimate(&estimate) {
                batch.add(&foxglove::POSES_IN_FRAME, &e);
            }
            estimate.valid = 0;
            assert_eq!(foxglove::estimate(&estimate), None);
        }
    }
    let optimum = views.optimum().unwrap();
    let first = &t.robots[0];
    let at_optimum = RobotTruth {
        id: first.id,
        x_m: optimum.x - first.offset.x,
        y_m: optimum.y - first.offset.y,
        ..Default::default()
    };
    let alone = views.figures(&WorldStateHeader::default(), &[at_optimum]);
    assert!(alone.team_mean_to_optimum_m.unwrap() < 1e-9, "{alone:?}");
    assert_eq!(alone.closest_pair, None);
    batch.add(&foxglove::FIGURES, &alone);
    for (level, what) in [
        (Level::Info, "started (pid 4242)"),
        (Level::Warning, "killed by SIGKILL"),
        (Level::Warning, "restarted after 0.1 s"),
        (Level::Error, "given up after 10 restarts in 60 s"),
    ] {
        batch.add(
            &foxglove::LOG,
            &foxglove::log(9_000_000_001, level, "agent-1", what),
        );
    }
}

#[test]
fn every_view_of_every_topology_is_valid_as_npm_publishes_the_schemas() {
    let mut batch = Batch::default();
    for (file, t) in topologies() {
        let before = batch.0.len();
        views_of(&t, &mut batch);
        views_of(&boxes_and_polygons(&t), &mut batch);
        assert!(batch.0.len() > before, "{file}: nothing to validate");
    }
    let failures = validate(&batch);
    assert!(
        failures.is_empty(),
        "{} invalid: {failures:#?}",
        failures.len()
    );
}

#[test]
fn broken_messages_are_rejected() {
    let t = &topologies()[0].1;
    let views = Views::new(t);
    let (state, robots) = &states(t)[0];
    let pose = serde_json::to_value(foxglove::truth(5, &robots[0]).unwrap()).unwrap();
    let scene = serde_json::to_value(views.robots_scene(state, robots)).unwrap();
    let log = serde_json::to_value(foxglove::log(1, Level::Info, "world", "started")).unwrap();
    let figures = serde_json::to_value(views.figures(state, robots)).unwrap();
    let broken = |v: &Value, f: &dyn Fn(&mut Value)| {
        let mut v = v.clone();
        f(&mut v);
        v
    };
    let batch = Batch(vec![
        // 0: fine.
        ("foxglove.PosesInFrame".into(), pose.clone()),
        // 1: a pose without orientation.
        (
            "foxglove.PosesInFrame".into(),
            broken(&pose, &|v| {
                v["poses"][0].as_object_mut().unwrap().remove("orientation");
            }),
        ),
        // 2: a field misspelt, which the schema itself would let by.
        (
            "foxglove.SceneUpdate".into(),
            broken(&scene, &|v| v["entities"][0]["colour"] = json!("red")),
        ),
        // 3: a level Foxglove does not have.
        (
            "foxglove.Log".into(),
            broken(&log, &|v| v["level"] = json!(9)),
        ),
        // 4: a position that is not a number (what serde writes for NaN).
        (
            "foxglove.SceneUpdate".into(),
            broken(&scene, &|v| {
                v["entities"][0]["cylinders"][0]["pose"]["position"]["x"] = Value::Null
            }),
        ),
        // 5: a figure this project's schema does not name.
        (
            "swarm.Figures".into(),
            broken(&figures, &|v| v["speed"] = json!(1.0)),
        ),
        // 6: fine.
        ("foxglove.Log".into(), log.clone()),
    ]);
    let failed: Vec<usize> = validate(&batch).iter().map(|(i, _)| *i).collect();
    assert_eq!(failed, [1, 2, 3, 4, 5]);
}

#[test]
fn the_vendored_schemas_are_the_published_ones_byte_for_byte() {
    let foxglove: Vec<_> = SCHEMAS
        .iter()
        .filter_map(|s| Some((s.name.strip_prefix("foxglove.")?.to_string(), s)))
        .collect();
    assert_eq!(foxglove.len(), 3);
    let names: Vec<String> = foxglove.iter().map(|(n, _)| n.clone()).collect();
    let published = node("dump", &names, "");
    for (name, schema) in &foxglove {
        let text = published[name].as_str().unwrap();
        assert!(
            text == schema.data,
            "assets/foxglove/{name}.json differs from npm's {:?}",
            PACKAGES[0]
        );
    }
}

/// The checker gives a camera without a height the one that sees the whole field
/// (pinhole, untilted, with a margin): the view drawn holds the field's corners.
#[test]
fn the_camera_of_the_real_topologies_sees_their_field() {
    for (file, t) in topologies() {
        // Seed 000's robots have no camera (the line scenarios leave it off): no view.
        if !t.camera.enabled {
            assert!(
                t.algorithm.law.is_formation(),
                "{file}: a rendezvous run without its camera"
            );
            assert_eq!(foxglove::camera_footprint(&t.camera), None, "{file}");
            continue;
        }
        let Some(view) = foxglove::camera_footprint(&t.camera) else {
            panic!("{file}: no camera view");
        };
        // Crossings of a ray to +x (the outline need not be convex: a lens's barrel
        // bows its sides).
        let inside = |p: Point2<f64>| {
            let crossings = (0..view.len())
                .filter(|&i| {
                    let (a, b) = (view[i], view[(i + 1) % view.len()]);
                    (a.y > p.y) != (b.y > p.y)
                        && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x)
                })
                .count();
            crossings % 2 == 1
        };
        for p in [
            t.field.min,
            t.field.max,
            Point2::new(t.field.min.x, t.field.max.y),
            Point2::new(t.field.max.x, t.field.min.y),
        ] {
            assert!(inside(p), "{file}: the corner {p:?} of the field");
        }
    }
}

/// Each view written through its [`foxglove::Schema`] lands in the MCAP under its
/// name, encoding `jsonschema` with the schema text, its messages `json`.
#[test]
fn a_segment_carries_each_view_under_its_schema() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("foxglove-segment");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(recorder::segment::file_name(1));
    let t = &topologies()[0].1;
    let views = Views::new(t);
    let mut segment =
        recorder::segment::Segment::create(&path, 1 << 20, std::time::Duration::from_secs(1))
            .unwrap();
    let mut write = |topic: &str, schema: &foxglove::Schema, json: Vec<u8>| {
        let id = schema.channel(&mut segment, topic).unwrap();
        segment.write(id, 0, 0, 0, &json).unwrap();
    };
    let (state, robots) = &states(t)[0];
    write(
        foxglove::TOPIC_SCENE_FIXED,
        &foxglove::SCENE_UPDATE,
        serde_json::to_vec(&views.fixed_scene(0)).unwrap(),
    );
    write(
        &foxglove::truth_topic(robots[0].id),
        &foxglove::POSES_IN_FRAME,
        serde_json::to_vec(&foxglove::truth(0, &robots[0]).unwrap()).unwrap(),
    );
    write(
        foxglove::TOPIC_LOG,
        &foxglove::LOG,
        serde_json::to_vec(&foxglove::log(0, Level::Info, "world", "started")).unwrap(),
    );
    write(
        foxglove::TOPIC_FIGURES,
        &foxglove::FIGURES,
        serde_json::to_vec(&views.figures(state, robots)).unwrap(),
    );
    segment.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut seen = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        let expected = SCHEMAS.iter().find(|s| s.name == schema.name).unwrap();
        assert_eq!(schema.encoding, foxglove::Schema::ENCODING);
        assert_eq!(&schema.data[..], expected.data.as_bytes());
        assert_eq!(m.channel.message_encoding, "json");
        let _: Value = serde_json::from_slice(&m.data).unwrap();
        seen.push(schema.name.clone());
    }
    assert_eq!(
        seen,
        [
            "foxglove.SceneUpdate",
            "foxglove.PosesInFrame",
            "foxglove.Log",
            "swarm.Figures"
        ]
    );
    let _ = std::fs::remove_dir_all(&dir);
}
