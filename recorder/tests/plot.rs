//! The run's pictures, drawn from every topology of `topologies/` with made-up
//! motion (each robot from its start to a place beside the optimum, its estimate a
//! few centimetres off), then written, read back and looked at pixel by pixel.
//!
//! `RECORDER_PLOT_SAMPLES=DIR` keeps one set of pictures per topology in `DIR`
//! (`DIR/<topology>/*.png`) to look at; otherwise every file is removed.

use nalgebra::{Point2, Vector2};
use recorder::plot::{draw, render, Picture, PlotError, RunData, MAX_PANELS};
use std::collections::{BTreeMap, HashSet};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use swarm::geometry::{team_optimum, Region};
use swarm::msg::{PoseMsg, RobotTruth};
use swarm::topology::Topology;

/// The ideal rendezvous scenario: the pictures' cases below are a rendezvous run's
/// (estimates, regions), whichever file sorts first in topologies/.
fn ideal_rendezvous() -> Topology {
    topologies()
        .into_iter()
        .find(|(n, _)| n == "ideal-rendezvous")
        .expect("ideal-rendezvous.toml")
        .1
}

fn topologies() -> Vec<(String, Topology)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../topologies");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("topologies/")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    files
        .iter()
        .map(|f| {
            let name = f
                .file_stem()
                .expect("a name")
                .to_string_lossy()
                .into_owned();
            let topo = swarm::topology::load(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            (name, topo)
        })
        .collect()
}

/// 20 s at 10 Hz: every robot goes from its start to its place on a ring round the
/// optimum (wide enough for the bodies), easing in and out, facing where it goes;
/// its estimate is the truth a few centimetres off.
fn run(topology: Topology) -> RunData {
    let regions: Vec<Region> = topology.robots.iter().map(|r| r.region.clone()).collect();
    let optimum = team_optimum(&regions, None);
    let n = topology.robots.len();
    let radius = topology
        .robots
        .iter()
        .map(|r| r.params.body_radius_m)
        .fold(0.0, f64::max);
    let ring = if n > 1 {
        (1.3 * radius / (PI / n as f64).sin()).max(0.05)
    } else {
        0.0
    };
    let mut truth = Vec::new();
    let mut estimates: BTreeMap<u32, Vec<(f64, PoseMsg)>> = BTreeMap::new();
    for k in 0..=200 {
        let t = k as f64 * 0.1;
        let s = (t / 15.0).min(1.0);
        let ease = s * s * (3.0 - 2.0 * s);
        let mut state = Vec::new();
        for (i, r) in topology.robots.iter().enumerate() {
            let angle = 2.0 * PI * i as f64 / n as f64;
            let goal = optimum + ring * Vector2::new(angle.cos(), angle.sin());
            let way = goal - r.start;
            let p = r.start + way * ease;
            let heading = if way.norm() > 0.0 {
                way.y.atan2(way.x)
            } else {
                r.start_heading_rad
            };
            state.push(RobotTruth {
                id: r.id,
                x_m: p.x,
                y_m: p.y,
                heading_rad: heading,
                ..Default::default()
            });
            let off = 0.03 * Vector2::new((t + i as f64).sin(), (1.3 * t).cos());
            let pose = PoseMsg {
                x_m: p.x + off.x,
                y_m: p.y + off.y,
                heading_rad: heading,
                valid: 1,
                ..Default::default()
            };
            estimates.entry(r.id).or_default().push((t, pose));
        }
        truth.push((t, state));
    }
    RunData {
        topology,
        truth,
        estimates,
    }
}

/// A fresh directory under the target's, removed when dropped.
struct OutDir {
    path: PathBuf,
    keep: bool,
}

impl OutDir {
    /// In `RECORDER_PLOT_SAMPLES`, if set, and kept there.
    fn sample(name: &str) -> OutDir {
        match std::env::var_os("RECORDER_PLOT_SAMPLES") {
            Some(samples) => {
                let path = Path::new(&samples).join(name);
                let _ = std::fs::remove_dir_all(&path);
                OutDir { path, keep: true }
            }
            None => OutDir::new(name),
        }
    }

    fn new(name: &str) -> OutDir {
        let path = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("plot-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        OutDir { path, keep: false }
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.keep {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

fn pixels(p: &Picture) -> impl Iterator<Item = [u8; 3]> + '_ {
    p.rgb.chunks_exact(3).map(|c| [c[0], c[1], c[2]])
}

/// The picture is drawn on: a fair share of ink, many colours (anti-aliased lines
/// and text), text in the title band, and `colour` (robot 1's) somewhere.
fn assert_drawn(p: &Picture, colour: [u8; 3]) {
    assert_eq!(
        p.rgb.len(),
        p.width as usize * p.height as usize * 3,
        "{}",
        p.name
    );
    let total = p.width as usize * p.height as usize;
    let inked = pixels(p).filter(|c| *c != [255, 255, 255]).count();
    assert!(
        inked * 50 > total,
        "{}: {inked} of {total} pixels drawn",
        p.name
    );
    let mut colours = HashSet::new();
    let many = pixels(p).any(|c| colours.insert(c) && colours.len() > 20);
    assert!(many, "{}: {} colours", p.name, colours.len());
    // Only the title's text is in the top 28 rows; its dark strokes show the font works.
    let band = &p.rgb[..p.width as usize * 28 * 3];
    let dark = band
        .chunks_exact(3)
        .filter(|c| c.iter().all(|v| *v < 100))
        .count();
    assert!(
        dark > 150,
        "{}: {dark} dark pixels in the title band",
        p.name
    );
    let robot = pixels(p).filter(|c| *c == colour).count();
    assert!(robot > 30, "{}: robot 1's colour on {robot} pixels", p.name);
}

/// The PNG file as a decoder reads it: its size from IHDR, and its pixels.
fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let bytes = std::fs::read(path).expect("the PNG written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&bytes[12..16], b"IHDR", "{}", path.display());
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    let (w, h) = (be(16), be(20));
    let mut reader = png::Decoder::new(std::io::Cursor::new(&bytes))
        .read_info()
        .expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("its pixels");
    assert_eq!(
        (info.width, info.height, info.color_type),
        (w, h, png::ColorType::Rgb)
    );
    buf.truncate(info.buffer_size());
    (w, h, buf)
}

const BLUE: [u8; 3] = [31, 119, 180];

#[test]
fn every_topology_gives_five_pictures_drawn_on_and_written_as_the_png_they_are() {
    for (k, (name, topo)) in topologies().into_iter().enumerate() {
        let n = topo.robots.len();
        let data = run(topo);
        let pictures = render(&data, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            pictures.skipped.is_empty(),
            "{name}: {:?}",
            pictures.skipped
        );
        let names: Vec<&str> = pictures.drawn.iter().map(|p| p.name).collect();
        // A formation has a line or a circle to judge where a rendezvous has its
        // optimum.
        let law = data.topology.algorithm.law;
        let goal = if law.is_circle() {
            "circle.png"
        } else if law.is_line() {
            "line.png"
        } else {
            "distance.png"
        };
        assert_eq!(
            names,
            [
                "paths.png",
                "panels.png",
                goal,
                "separation.png",
                "error.png"
            ],
            "{name}"
        );
        let colour = |p: &Picture| {
            if n > 10 && p.name != "separation.png" {
                // Past ten robots the hues are spread round the wheel.
                pixels(p).find(|c| *c != [255; 3]).unwrap_or(BLUE)
            } else {
                BLUE
            }
        };
        for p in &pictures.drawn {
            let c = if p.name == "separation.png" {
                [0, 0, 0]
            } else {
                colour(p)
            };
            assert_drawn(p, c);
        }
        let sizes: Vec<(u32, u32)> = pictures.drawn.iter().map(|p| (p.width, p.height)).collect();
        assert_eq!(sizes[0], (1200, 900), "{name}");
        assert_eq!(sizes[1].0, 3 * 440, "{name}: six panels, three across");
        assert!(
            sizes[2..].iter().all(|s| *s == (1100, 640)),
            "{name}: {sizes:?}"
        );

        let out = OutDir::sample(&name);
        let written = pictures
            .write(&out.path)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(written.len(), 5);
        for (path, p) in written.iter().zip(&pictures.drawn) {
            assert_eq!(path, &out.path.join(p.name));
            let (w, h, rgb) = decode(path);
            assert_eq!((w, h), (p.width, p.height), "{}", path.display());
            assert!(
                rgb == p.rgb,
                "{}: the file is not the picture drawn",
                path.display()
            );
        }
        if k == 0 {
            // Drawing again over the same files replaces them.
            assert_eq!(draw(&data, &[], &out.path).expect("drawn again"), written);
        }
    }
}

#[test]
fn a_picture_without_its_data_is_skipped_with_the_reason_and_not_written() {
    let topo = ideal_rendezvous();
    let mut data = run(topo);
    data.estimates.clear();
    let pictures = render(&data, &[]).expect("drawn");
    assert_eq!(pictures.drawn.len(), 4);
    assert_eq!(pictures.skipped.len(), 1);
    assert_eq!(pictures.skipped[0].name, "error.png");
    assert_eq!(pictures.skipped[0].why, "no pose estimates");

    data.topology.robots.truncate(1);
    let out = OutDir::new("skipped");
    let written = draw(&data, &[], &out.path).expect("drawn");
    let names: Vec<String> = written
        .iter()
        .map(|p| {
            p.file_name()
                .expect("a file")
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    assert_eq!(names, ["paths.png", "panels.png", "distance.png"]);
    let pictures = render(&data, &[]).expect("drawn");
    let why: Vec<(&str, &str)> = pictures
        .skipped
        .iter()
        .map(|s| (s.name, s.why.as_str()))
        .collect();
    assert_eq!(
        why,
        [
            ("separation.png", "one robot: no pair"),
            ("error.png", "no pose estimates")
        ]
    );
    assert!(!out.path.join("error.png").exists());
}

#[test]
fn regions_of_every_shape_are_drawn_in_their_robots_colour() {
    let (_, topo) = topologies()
        .into_iter()
        .find(|(n, _)| n == "thesis-ellipses")
        .expect("thesis-ellipses.toml");
    let mut topo = topo;
    let p = Point2::new;
    topo.robots[0].region = Region::Box {
        min: p(0.8, 0.8),
        max: p(1.6, 1.3),
    };
    topo.robots[1].region = Region::Polygon {
        vertices: vec![p(2.4, 0.6), p(3.2, 0.7), p(3.0, 1.3), p(2.5, 1.2)],
    };
    topo.robots[2].region = Region::Circle {
        center: p(2.8, 2.1),
        radius: 0.35,
    };
    let data = run(topo);
    let pictures = render(&data, &[0.0, 20.0]).expect("drawn");
    let panels = &pictures.drawn[1];
    assert_eq!(panels.width, 2 * 440, "two panels side by side");
    // Regions are filled with their robot's colour at 12% over white: nothing else is.
    let tint = |c: [u8; 3]| c.map(|v| 255.0 - 0.12 * (255.0 - f64::from(v)));
    for picture in &pictures.drawn[..2] {
        for c in [BLUE, [255, 127, 14], [44, 160, 44], [214, 39, 40]] {
            let want = tint(c);
            let near = |x: &[u8; 3]| {
                x.iter()
                    .zip(&want)
                    .all(|(a, b)| (f64::from(*a) - b).abs() <= 2.0)
            };
            let on = pixels(picture).filter(near).count();
            assert!(
                on > 1000,
                "{}: region of {c:?} on {on} pixels",
                picture.name
            );
        }
    }
}

#[test]
fn bad_input_is_an_error_that_says_what_and_never_a_panic() {
    let topo = ideal_rendezvous();
    let mut data = run(topo);

    let empty = RunData {
        truth: Vec::new(),
        ..data.clone()
    };
    let e = render(&empty, &[]).expect_err("no state");
    assert!(matches!(e, PlotError::Empty(_)), "{e:?}");
    assert_eq!(e.to_string(), "nothing to plot: the run has no world state");

    for at in [vec![f64::NAN], vec![1.0; MAX_PANELS + 1]] {
        let e = render(&data, &at).expect_err("bad instants");
        assert!(matches!(e, PlotError::Instants(_)), "{e:?}");
    }

    // A file where the directory should be.
    let out = OutDir::new("not-a-directory");
    std::fs::create_dir_all(&out.path).expect("made");
    let file = out.path.join("file");
    std::fs::write(&file, b"x").expect("written");
    let e = draw(&data, &[], &file.join("plots")).expect_err("unwritable");
    match &e {
        PlotError::Io(path, _) => assert_eq!(path, &file.join("plots")),
        e => panic!("{e:?}"),
    }
    assert!(
        e.to_string()
            .contains(&file.join("plots").display().to_string()),
        "{e}"
    );

    // Wild, missing and unknown poses, states out of order, a lone state: drawn all
    // the same (a wild estimate is cut at the edge of the floor, not drawn to it).
    let first = data.truth[0].1.clone();
    data.truth[3].1[0].x_m = f64::NAN;
    data.truth[4].1.clear();
    data.truth[5].1.push(RobotTruth {
        id: 999,
        ..Default::default()
    });
    data.truth.swap(10, 20);
    data.truth.push((f64::INFINITY, first));
    for poses in data.estimates.values_mut() {
        poses[7].1.x_m = 1e12;
        poses[8].1.y_m = f64::NEG_INFINITY;
        poses[10].1.x_m = f64::MAX;
        poses[11].1.x_m = -f64::MAX;
        poses[9].0 = f64::NAN;
    }
    data.truth[6].1[1].x_m = 1e300;
    data.truth[7].1[1].y_m = -f64::MAX;
    let pictures = render(&data, &[-100.0, 1e9]).expect("drawn");
    assert_eq!(pictures.drawn.len(), 5);
    data.truth.truncate(1);
    let pictures = render(&data, &[]).expect("one state");
    assert_eq!(pictures.drawn.len(), 5);

    // A team too large to list in a legend.
    let load_32 = topologies().into_iter().find(|(name, _)| name == "load-32");
    let mut data = run(load_32.expect("topologies/load-32.toml").1);
    assert_eq!(data.topology.robots.len(), 32, "load-32");
    let more: Vec<_> = data
        .topology
        .robots
        .iter()
        .map(|r| {
            let mut r = r.clone();
            r.id += 100;
            r.start.x += 0.35;
            r
        })
        .collect();
    data.topology.robots.extend(more);
    let pictures = render(&run(data.topology), &[]).expect("drawn");
    assert_eq!(pictures.drawn.len(), 5);
    assert!(pictures
        .drawn
        .iter()
        .all(|p| p.width <= 1320 && p.height <= 1100));

    // A topology no file would give: a field and a body beyond any run, a region
    // wider than the Earth, one with no finite number.
    let mut data = run(ideal_rendezvous());
    data.topology.field.max.x = 1e300;
    data.topology.robots[0].params.body_radius_m = f64::MAX;
    data.topology.robots[1].region = Region::Circle {
        center: Point2::new(1.0, 1.0),
        radius: 1e9,
    };
    data.topology.robots[2].region = Region::Polygon {
        vertices: vec![Point2::new(f64::NAN, 0.0); 3],
    };
    let pictures = render(&data, &[]).expect("drawn");
    // The optimum of a region of NaNs is unspecified: its picture may be left out.
    let skipped: Vec<&str> = pictures.skipped.iter().map(|s| s.name).collect();
    assert!(
        skipped.is_empty() || skipped == ["distance.png"],
        "{skipped:?}"
    );
    assert_eq!(pictures.drawn.len() + skipped.len(), 5);
}

/// A circle law's run (line-modified's Nomads asked for a circle of 28 in): the
/// robots spiral in from their starts onto a circle of 20 in (the paper's circles
/// came out short), one of them 3 in off it. `paths.png` shows the fitted circle
/// (black) and the desired one (red) about its centre; `circle.png` replaces
/// `line.png`; there are no estimates, so no `error.png`.
#[test]
fn a_circle_formation_draws_its_circles_and_circle_png() {
    let (_, mut topo) = topologies()
        .into_iter()
        .find(|(n, _)| n == "line-modified")
        .expect("line-modified.toml");
    let inch = 0.0254;
    topo.name = "circle-sketch".into();
    topo.algorithm.law = swarm::topology::Law::CircleExisting;
    topo.algorithm
        .formation
        .as_mut()
        .expect("a formation")
        .radius_m = Some(28.0 * inch);
    let n = topo.robots.len();
    let centre = Point2::new(360.0 * inch, 360.0 * inch);
    let mut truth = Vec::new();
    for k in 0..=300 {
        let t = k as f64 * 0.5;
        let s = (t / 100.0).min(1.0);
        let ease = s * s * (3.0 - 2.0 * s);
        let state = topo
            .robots
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let a = 2.0 * PI * i as f64 / n as f64 + 0.4;
                let radius = (20.0 + if i == 0 { 3.0 } else { 0.0 }) * inch;
                let goal = centre + radius * Vector2::new(a.cos(), a.sin());
                let p = r.start + (goal - r.start) * ease;
                RobotTruth {
                    id: r.id,
                    x_m: p.x,
                    y_m: p.y,
                    heading_rad: a,
                    ..Default::default()
                }
            })
            .collect();
        truth.push((t, state));
    }
    let data = RunData {
        topology: topo,
        truth,
        estimates: BTreeMap::new(),
    };
    let pictures = render(&data, &[]).expect("drawn");
    let names: Vec<&str> = pictures.drawn.iter().map(|p| p.name).collect();
    assert_eq!(
        names,
        ["paths.png", "panels.png", "circle.png", "separation.png"]
    );
    let why: Vec<&str> = pictures.skipped.iter().map(|s| s.why.as_str()).collect();
    assert_eq!(why, ["no pose estimates"]);
    for p in &pictures.drawn {
        let c = if p.name == "separation.png" {
            [0, 0, 0]
        } else {
            BLUE
        };
        assert_drawn(p, c);
    }
    // The desired circle's red, on the floor and as the radius's level.
    let red = [200, 30, 30];
    for p in [&pictures.drawn[0], &pictures.drawn[2]] {
        let on = pixels(p).filter(|c| *c == red).count();
        assert!(on > 200, "{}: red on {on} pixels", p.name);
    }
    let out = OutDir::sample("circle-sketch");
    pictures.write(&out.path).expect("written");
}
