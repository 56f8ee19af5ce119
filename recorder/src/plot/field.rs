//! The floor seen from above: `paths.png` (the whole run; a circle formation's with
//! the circle fitted through the team at the end and the desired one about its
//! centre) and `panels.png` (the team at a few instants, as the thesis's "(a)
//! initial" to "(f) final" figures). Their legends list only what is drawn.

use super::canvas::{
    fail, floor_chart, font, outline, picture, polyline, robot_colour, shape, text, titled, Area,
    Chart, INK,
};
use super::data::{Scene, State};
use super::legend::{self, mark, Legend, Mark, Swatch};
use super::view::{clip, thin, View};
use super::{Outcome, PlotError};
use nalgebra::{Point2, Vector2};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use swarm::geometry::Region;

const PATHS: &str = "paths.png";
/// The desired circle's red (the series' threshold colour).
const DESIRED: RGBColor = RGBColor(200, 30, 30);
const PANELS: &str = "panels.png";

/// The floor the pictures show: the field, the regions, the optimum and every true
/// position (estimates are left out: a wild one would shrink everything else).
fn floor_view(scene: &Scene) -> View {
    let field = scene.run.topology.field;
    // A formation's field is wider than its sonars reach, so that no wall echoes
    // (seed 000's field is "obstacle-free"): its pictures show where the robots went.
    let mut points = if scene.formation {
        Vec::new()
    } else {
        vec![field.min, field.max]
    };
    for r in &scene.robots {
        let (lo, hi) = r.region.bounding_box();
        points.extend([lo, hi]);
    }
    points.extend(scene.optimum);
    points.extend(scene.weighted);
    // A circle formation's fitted and desired circles, whole.
    for c in circles(scene) {
        let d = nalgebra::Vector2::new(c.radius, c.radius);
        points.extend([c.centre - d, c.centre + d]);
    }
    // The bodies, not only their centres.
    for r in &scene.robots {
        let d = nalgebra::Vector2::new(r.body_radius_m, r.body_radius_m);
        points.extend(
            scene
                .truth_path(r.id)
                .into_iter()
                .flat_map(|p| [p - d, p + d]),
        );
    }
    View::around(points, 0.03)
}

/// A circle formation's circles on the floor at the last state: the one fitted
/// through the team, and the desired radius about its centre.
fn circles(scene: &Scene) -> Vec<swarm::circles::Circle> {
    if !scene.circle {
        return Vec::new();
    }
    let Some(fitted) = scene.fitted_circle(scene.last()) else {
        return Vec::new();
    };
    let mut c = vec![fitted];
    c.extend(scene.desired_radius_m.map(|radius| swarm::circles::Circle {
        centre: fitted.centre,
        radius,
    }));
    c
}

/// The field's walls as drawn.
fn walls(scene: &Scene) -> Vec<Point2<f64>> {
    let field = scene.run.topology.field;
    outline(&Region::Box {
        min: field.min,
        max: field.max,
    })
}

/// Whether the walls are drawn: some of them are in the floor's view (always for a
/// rendezvous, whose view holds the field; a formation's is framed on the robots).
/// Judged on the view before it is widened to the chart's aspect, which every chart
/// of the floor holds, so that what the legend lists is drawn on each.
fn walls_shown(scene: &Scene) -> bool {
    !clip(&walls(scene), &floor_view(scene)).is_empty()
}

/// A line under the title: the run, and what the optimum means for its graph.
fn note(scene: &Scene) -> String {
    let topo = &scene.run.topology;
    let mut note = format!(
        "{} robots, law {}, {:.1} to {:.1} s simulated",
        scene.robots.len(),
        topo.algorithm.law,
        scene.first().t_s,
        scene.last().t_s
    );
    if !scene.spanning_tree {
        note.push_str("; no spanning tree: the optimum is no common meeting point");
    } else if scene.weighted.is_some() {
        note.push_str("; directed, unbalanced graph: the team minimises a weighted sum (+)");
    }
    note
}

/// Walls, regions and the optimum: what every view of the floor shows first.
fn draw_floor(
    chart: &Chart,
    name: &'static str,
    view: &View,
    scene: &Scene,
) -> Result<(), PlotError> {
    let area = chart.plotting_area();
    if walls_shown(scene) {
        polyline(area, name, view, &walls(scene), INK.stroke_width(3))?;
    }
    let n = scene.robots.len();
    // A formation robot has no region.
    for r in scene.robots.iter().filter(|_| !scene.formation) {
        let c = robot_colour(r.index, n);
        let line = outline(&r.region);
        shape(area, name, view, &line, c.mix(0.12), c.stroke_width(2))?;
    }
    draw_optima(chart, name, view, scene)
}

fn draw_optima(
    chart: &Chart,
    name: &'static str,
    view: &View,
    scene: &Scene,
) -> Result<(), PlotError> {
    let area = chart.plotting_area();
    let at = |p: Point2<f64>| view.contains((p.x, p.y)).then_some((p.x, p.y));
    if let Some(w) = scene.weighted.and_then(at) {
        mark(area, name, w, Mark::Plus, BLACK, 8)?;
    }
    if let Some(o) = scene.optimum.and_then(at) {
        mark(area, name, o, Mark::Cross, BLACK, 7)?;
    }
    Ok(())
}

/// The legend entries of what `draw_floor` draws.
fn optimum_entries(scene: &Scene) -> Vec<(Swatch, String)> {
    let mut entries = Vec::new();
    if walls_shown(scene) {
        entries.push((Swatch::Line(INK, 3), "field walls".to_string()));
    }
    if !scene.formation {
        entries.push((Swatch::Region(INK), "robot's region".to_string()));
    }
    if scene.optimum.is_some() {
        entries.push((Swatch::Mark(Mark::Cross, BLACK), "team optimum".into()));
    }
    if scene.weighted.is_some() {
        entries.push((Swatch::Mark(Mark::Plus, BLACK), "weighted optimum".into()));
    }
    entries
}

fn robot_entries(scene: &Scene) -> Vec<(Swatch, String)> {
    let robots: Vec<(usize, u32)> = scene.robots.iter().map(|r| (r.index, r.id)).collect();
    legend::robot_entries(&robots, scene.robots.len())
}

/// Metres per pixel across the chart.
fn metres_per_px(chart: &Chart, view: &View) -> f64 {
    let (w, _) = chart.plotting_area().dim_in_pixel();
    (view.x.1 - view.x.0) / f64::from(w.max(1))
}

/// `paths.png`'s legend: what it draws.
fn paths_legend(scene: &Scene, circles: &[swarm::circles::Circle]) -> Vec<(Swatch, String)> {
    let mut legend = robot_entries(scene);
    legend.push((Swatch::Line(INK, 2), "true path".to_string()));
    // A formation's robots keep no estimate in a common frame: none is recorded.
    if scene.has_estimates() {
        legend.push((Swatch::Dashed(INK), "estimate".to_string()));
    }
    legend.extend([
        (Swatch::Mark(Mark::Ring, INK), "start".to_string()),
        (Swatch::Mark(Mark::Square, INK), "end".to_string()),
    ]);
    if let Some(fitted) = circles.first() {
        legend.push((
            Swatch::Dashed(BLACK),
            format!("fitted circle at the end, r = {:.3} m", fitted.radius),
        ));
        legend.push((Swatch::Mark(Mark::Plus, BLACK), "its centre".to_string()));
    }
    if let Some(desired) = circles.get(1) {
        legend.push((
            Swatch::Dashed(DESIRED),
            format!("desired radius {:.3} m", desired.radius),
        ));
    }
    legend.extend(optimum_entries(scene));
    legend
}

/// `paths.png`: the field, the regions, the optimum, and every robot's true path
/// (solid) and estimate (dashed, same colour), with its start and end.
pub(super) fn paths(scene: &Scene) -> Outcome {
    let circles = circles(scene);
    let legend = paths_legend(scene, &circles);
    let title = format!("{}: paths on the floor", scene.run.topology.name);
    Ok(Ok(picture(PATHS, (1200, 900), |root| {
        let body = titled(root, PATHS, &title, Some(&note(scene)))?;
        let (w, h) = body.dim_in_pixel();
        let legend = Legend::down(legend, h);
        let (floor, side) = body.split_horizontally(w.saturating_sub(legend.size().0));
        let (chart, view) = floor_chart(&floor, PATHS, floor_view(scene), 15.0)?;
        draw_floor(&chart, PATHS, &view, scene)?;
        let step = metres_per_px(&chart, &view) * 0.75;
        let area = chart.plotting_area();
        let n = scene.robots.len();
        for r in &scene.robots {
            let c = robot_colour(r.index, n);
            for piece in clip(&thin(&scene.estimate_path(r.id), step), &view) {
                area.draw(&DashedPathElement::new(
                    piece,
                    7,
                    5,
                    c.mix(0.9).stroke_width(1),
                ))
                .map_err(fail(PATHS))?;
            }
            let truth = scene.truth_path(r.id);
            polyline(area, PATHS, &view, &thin(&truth, step), c.stroke_width(2))?;
            let ends = [
                (truth.first(), Mark::Ring, 6),
                (truth.last(), Mark::Square, 5),
            ];
            for (p, m, size) in ends {
                if let Some(p) = p.filter(|p| view.contains((p.x, p.y))) {
                    mark(area, PATHS, (p.x, p.y), m, c, size)?;
                }
            }
        }
        for (k, c) in circles.iter().enumerate() {
            let colour = if k == 0 { BLACK } else { DESIRED };
            // Finer than a region's outline: these are drawn framed on the team.
            let line: Vec<Point2<f64>> = (0..=720)
                .map(|i| {
                    let a = std::f64::consts::TAU * f64::from(i) / 720.0;
                    c.centre + c.radius * Vector2::new(a.cos(), a.sin())
                })
                .collect();
            for piece in clip(&line, &view) {
                area.draw(&DashedPathElement::new(piece, 9, 6, colour.stroke_width(2)))
                    .map_err(fail(PATHS))?;
            }
        }
        if let Some(fitted) = circles.first() {
            let c = (fitted.centre.x, fitted.centre.y);
            if view.contains(c) {
                mark(area, PATHS, c, Mark::Plus, BLACK, 5)?;
            }
        }
        // The optimum on top of the paths that end on it.
        draw_optima(&chart, PATHS, &view, scene)?;
        legend.draw(&side, PATHS)
    })?))
}

/// Size of one panel, in pixels.
const PANEL: (u32, u32) = (440, 410);
/// Height of the page's title and note.
const HEADER_H: u32 = 66;

/// `panels.png`: a grid of small views of the floor at the instants `at` (the
/// state nearest to each), each with the regions, the optimum, the robots' bodies
/// (circles of their radius, a tick towards the heading) and their paths so far.
pub(super) fn panels(scene: &Scene, at: &[f64]) -> Outcome {
    let states = scene.instants(at);
    let n = states.len();
    let cols = match n {
        0..=3 => n.max(1),
        4 => 2,
        5..=9 => 3,
        _ => (n as f64).sqrt().ceil() as usize,
    };
    let rows = n.div_ceil(cols).max(1);
    let width = cols as u32 * PANEL.0;
    let mut entries = robot_entries(scene);
    entries.extend([
        (Swatch::Body(INK), "body, heading".to_string()),
        (
            Swatch::Line(RGBColor(170, 170, 170), 1),
            "path so far".to_string(),
        ),
    ]);
    entries.extend(optimum_entries(scene));
    font(PANELS)?;
    let legend = Legend::across(entries, width);
    let height = HEADER_H + rows as u32 * PANEL.1 + legend.size().1;
    let title = format!("{}: the team at {n} instants", scene.run.topology.name);
    let span = scene.last().t_s - scene.first().t_s;
    let view = floor_view(scene);
    Ok(Ok(picture(PANELS, (width, height), |root| {
        let (header, rest) = root.split_vertically(HEADER_H);
        titled(&header, PANELS, &title, Some(&note(scene)))?;
        let (grid, foot) = rest.split_vertically(rows as u32 * PANEL.1);
        let cells = grid.split_evenly((rows, cols));
        for (k, (state, cell)) in states.iter().zip(&cells).enumerate() {
            let label = format!("({}) t = {}", letter(k), seconds(state.t_s, span));
            panel(scene, state, cell, &label, view)?;
        }
        legend.draw(&foot, PANELS)
    })?))
}

/// `a` to `z` (at most 26 panels are asked for).
fn letter(k: usize) -> char {
    char::from(b'a' + (k % 26) as u8)
}

/// A time with as many decimals as the run's length calls for.
fn seconds(t_s: f64, span_s: f64) -> String {
    let decimals = if span_s < 2.0 { 2 } else { 1 };
    format!("{t_s:.decimals$} s")
}

fn panel(
    scene: &Scene,
    state: &State,
    cell: &Area,
    label: &str,
    view: View,
) -> Result<(), PlotError> {
    let area = cell.titled(label, text(17.0)).map_err(fail(PANELS))?;
    let (chart, view) = floor_chart(&area, PANELS, view, 12.0)?;
    draw_floor(&chart, PANELS, &view, scene)?;
    let plot = chart.plotting_area();
    let step = metres_per_px(&chart, &view);
    // A point robot has no body: a dot of a few pixels with a tick of 3% of the view.
    let tick_m = 0.03 * (view.x.1 - view.x.0);
    let n = scene.robots.len();
    for r in &scene.robots {
        let c = robot_colour(r.index, n);
        let so_far: Vec<Point2<f64>> = scene
            .states
            .iter()
            .take_while(|s| s.t_s <= state.t_s)
            .filter_map(|s| s.position(r.id))
            .collect();
        let trail = c.mix(0.4).stroke_width(1);
        polyline(plot, PANELS, &view, &thin(&so_far, step), trail)?;
        let Some((p, heading)) = state.pose(r.id) else {
            continue;
        };
        let radius = r.body_radius_m;
        let reach = if radius > 0.0 { radius } else { tick_m };
        let tip = p + reach * Vector2::new(heading.cos(), heading.sin());
        if radius > 0.0 {
            let body = outline(&Region::Circle { center: p, radius });
            shape(plot, PANELS, &view, &body, c.mix(0.35), c.stroke_width(2))?;
        } else if view.contains((p.x, p.y)) {
            plot.draw(&Circle::new((p.x, p.y), 4, c.filled()))
                .map_err(fail(PANELS))?;
        }
        polyline(plot, PANELS, &view, &[p, tip], INK.stroke_width(2))?;
    }
    draw_optima(&chart, PANELS, &view, scene)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::RunData;
    use swarm::msg::{PoseMsg, RobotTruth};

    fn labels(entries: Vec<(Swatch, String)>) -> Vec<String> {
        entries.into_iter().map(|(_, l)| l).collect()
    }

    fn has(labels: &[String], label: &str) -> bool {
        labels.iter().any(|l| l == label)
    }

    /// `file`'s robots at `at(i)` in one state, with estimates or not.
    fn run(file: &str, at: impl Fn(usize) -> Point2<f64>, estimates: bool) -> RunData {
        let path = format!("{}/../topologies/{file}", env!("CARGO_MANIFEST_DIR"));
        let topology = swarm::topology::load(path.as_ref()).expect("the topology loads");
        let state: Vec<RobotTruth> = topology
            .robots
            .iter()
            .enumerate()
            .map(|(i, r)| RobotTruth {
                id: r.id,
                x_m: at(i).x,
                y_m: at(i).y,
                ..Default::default()
            })
            .collect();
        let mut data = RunData {
            topology,
            truth: vec![(0.0, state)],
            estimates: Default::default(),
        };
        if estimates {
            let pose = PoseMsg {
                valid: 1,
                ..Default::default()
            };
            data.estimates.insert(1, vec![(0.0, pose)]);
        }
        data
    }

    #[test]
    fn the_legend_lists_walls_and_estimates_only_when_they_are_drawn() {
        // A rendezvous: the whole field, the estimates.
        let data = run(
            "thesis-circles.toml",
            |i| Point2::new(1.0 + 0.3 * i as f64, 1.0),
            true,
        );
        let scene = Scene::new(&data).unwrap();
        let got = labels(paths_legend(&scene, &[]));
        assert!(has(&got, "field walls") && has(&got, "estimate"), "{got:?}");
        // A line formation in the middle of its field, no estimates: neither.
        let middle = |i: usize| Point2::new(9.0 + 0.6 * i as f64, 9.0);
        let data = run("line-modified.toml", middle, false);
        let scene = Scene::new(&data).unwrap();
        assert!(!walls_shown(&scene));
        let got = labels(paths_legend(&scene, &circles(&scene)));
        assert!(
            !has(&got, "field walls") && !has(&got, "estimate"),
            "{got:?}"
        );
        assert!(!got.iter().any(|l| l.contains("circle")), "{got:?}");
        // Robots along a wall: the walls are in view, and listed.
        let data = run(
            "line-modified.toml",
            |i| Point2::new(1.0 + 0.6 * i as f64, 0.2),
            false,
        );
        let scene = Scene::new(&data).unwrap();
        assert!(has(&labels(paths_legend(&scene, &[])), "field walls"));
    }

    #[test]
    fn a_circle_formation_has_its_fitted_and_desired_circles() {
        let ring = |i: usize| {
            let a = std::f64::consts::TAU * i as f64 / 6.0;
            Point2::new(9.0 + 0.5 * a.cos(), 9.0 + 0.5 * a.sin())
        };
        let mut data = run("line-modified.toml", ring, false);
        data.topology.algorithm.law = swarm::topology::Law::CircleExisting;
        if let Some(f) = data.topology.algorithm.formation.as_mut() {
            f.radius_m = Some(0.7);
        }
        let scene = Scene::new(&data).unwrap();
        let c = circles(&scene);
        assert_eq!(c.len(), 2);
        assert!((c[0].radius - 0.5).abs() < 1e-9 && (c[1].radius - 0.7).abs() < 1e-12);
        assert!((c[0].centre - Point2::new(9.0, 9.0)).norm() < 1e-9);
        // The desired circle is in view whole.
        let v = floor_view(&scene);
        assert!(
            v.x.0 < 8.3 && v.x.1 > 9.7 && v.y.0 < 8.3 && v.y.1 > 9.7,
            "{v:?}"
        );
        let got = labels(paths_legend(&scene, &c));
        assert!(
            has(&got, "fitted circle at the end, r = 0.500 m")
                && has(&got, "desired radius 0.700 m"),
            "{got:?}"
        );
    }
}
