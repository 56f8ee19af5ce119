//! Quantities over simulated time: `distance.png` (to the optimum), `line.png` (a
//! line formation's straightness), `circle.png` (a circle formation's radius and
//! roundness), `separation.png` (the closest approach of two robots) and `error.png`
//! (each robot's estimate).

use super::canvas::{fail, mesh, picture, robot_colour, titled};
use super::data::Scene;
use super::legend::{robot_entries, Legend, Swatch};
use super::{Outcome, PlotError, Skipped};
use plotters::element::DashedPathElement;
use plotters::prelude::*;

const DISTANCE: &str = "distance.png";
const SEPARATION: &str = "separation.png";
const ERROR: &str = "error.png";
const LINE: &str = "line.png";
const CIRCLE: &str = "circle.png";

const SIZE: (u32, u32) = (1100, 640);
const CONTACT: RGBColor = RGBColor(200, 30, 30);
/// The formed threshold on `circle.png`, apart from the desired radius's red and the
/// radial RMS's black.
const THRESHOLD: RGBColor = RGBColor(150, 150, 150);

/// One curve.
struct Curve {
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    width: u32,
    dashed: bool,
}

/// A chart of `curves` over simulated time, with horizontal `levels`, on a page
/// with a title and a legend beside.
struct TimeChart<'a> {
    name: &'static str,
    title: String,
    note: Option<String>,
    y_desc: &'a str,
    curves: Vec<Curve>,
    levels: Vec<(f64, RGBColor)>,
    legend: Vec<(Swatch, String)>,
}

fn skipped(name: &'static str, why: &str) -> Outcome {
    Ok(Err(Skipped {
        name,
        why: why.to_string(),
    }))
}

/// `distance.png`: the team mean's distance to the optimum, and each robot's (the
/// summary's `mean_error_m` and `max_robot_error_m`, over the whole run); on an
/// unbalanced digraph also the team mean's distance to the weighted optimum.
pub(super) fn distance(scene: &Scene) -> Outcome {
    let Some(optimum) = scene.optimum else {
        return skipped(DISTANCE, "the regions give no team optimum");
    };
    let n = scene.robots.len();
    let mut curves = Vec::new();
    let mut legend = vec![(Swatch::Line(BLACK, 3), "team mean".to_string())];
    if let Some(w) = scene.weighted {
        curves.push(Curve {
            points: scene.mean_distance(w),
            colour: BLACK,
            width: 2,
            dashed: true,
        });
        legend.push((
            Swatch::Dashed(BLACK),
            "team mean to the weighted optimum".into(),
        ));
    }
    for r in &scene.robots {
        let colour = robot_colour(r.index, n);
        curves.push(Curve {
            points: scene.robot_distance(r.id, optimum),
            colour,
            width: 1,
            dashed: false,
        });
    }
    let listed: Vec<(usize, u32)> = scene.robots.iter().map(|r| (r.index, r.id)).collect();
    legend.extend(robot_entries(&listed, n));
    // The team mean last: on top.
    curves.push(Curve {
        points: scene.mean_distance(optimum),
        colour: BLACK,
        width: 3,
        dashed: false,
    });
    let note = (!scene.spanning_tree)
        .then(|| "no spanning tree: the optimum is no common meeting point".to_string());
    time_chart(
        scene,
        TimeChart {
            name: DISTANCE,
            title: format!("{}: distance to the team optimum", scene.run.topology.name),
            note,
            y_desc: "distance to the optimum (m)",
            curves,
            levels: Vec::new(),
            legend,
        },
    )
}

/// `line.png` (formation laws): the team's RMS distance to the line fitted through
/// it (the summary's `straightness_m`), with the threshold of `formed`.
pub(super) fn line(scene: &Scene) -> Outcome {
    let Some(f) = scene.run.topology.algorithm.formation else {
        return skipped(LINE, "not a line formation");
    };
    let points = scene.straightness();
    if points.is_empty() {
        return skipped(LINE, "no world state has two robots apart");
    }
    let n = scene.robots.len();
    let mut curves: Vec<Curve> = scene
        .robots
        .iter()
        .map(|r| Curve {
            points: scene.line_distance(r.id),
            colour: robot_colour(r.index, n),
            width: 1,
            dashed: false,
        })
        .collect();
    // The team's last: on top.
    curves.push(Curve {
        points,
        colour: BLACK,
        width: 3,
        dashed: false,
    });
    let mut legend = vec![
        (Swatch::Line(BLACK, 3), "team (RMS)".to_string()),
        (
            Swatch::Dashed(CONTACT),
            format!("formed under {:.3} m", f.formed_rms_m),
        ),
    ];
    let listed: Vec<(usize, u32)> = scene.robots.iter().map(|r| (r.index, r.id)).collect();
    legend.extend(robot_entries(&listed, n));
    time_chart(
        scene,
        TimeChart {
            name: LINE,
            title: format!("{}: distance to the fitted line", scene.run.topology.name),
            note: Some(
                "each robot's, and the team's RMS, perpendicular distance to the least-squares line through the true positions"
                    .into(),
            ),
            y_desc: "distance to the line (m)",
            curves,
            levels: vec![(f.formed_rms_m, CONTACT)],
            legend,
        },
    )
}

/// `circle.png` (circle laws): the radius of the circle fitted through the team and
/// the team's RMS distance to it (the summary's `circle_radius_m` and
/// `radial_rms_m`), each robot's distance from its centre, the desired radius and
/// the threshold of `formed`.
pub(super) fn circle(scene: &Scene) -> Outcome {
    let Some(f) = scene.run.topology.algorithm.formation else {
        return skipped(CIRCLE, "not a circle formation");
    };
    let (radius, rms) = scene.roundness();
    if radius.is_empty() {
        return skipped(CIRCLE, "no world state has three robots off one line");
    }
    let n = scene.robots.len();
    let mut curves: Vec<Curve> = scene
        .robots
        .iter()
        .map(|r| Curve {
            points: scene.centre_distance(r.id),
            colour: robot_colour(r.index, n),
            width: 1,
            dashed: false,
        })
        .collect();
    // The team's last: on top.
    // Dashed black: apart from every robot's colour.
    curves.push(Curve {
        points: rms,
        colour: BLACK,
        width: 2,
        dashed: true,
    });
    curves.push(Curve {
        points: radius,
        colour: BLACK,
        width: 3,
        dashed: false,
    });
    let mut legend = vec![
        (Swatch::Line(BLACK, 3), "fitted radius".to_string()),
        (Swatch::Dashed(BLACK), "radial RMS".to_string()),
    ];
    let mut levels = Vec::new();
    if let Some(r) = scene.desired_radius_m {
        legend.push((Swatch::Dashed(CONTACT), format!("desired radius {r:.3} m")));
        levels.push((r, CONTACT));
    }
    legend.push((
        Swatch::Dashed(THRESHOLD),
        format!("formed under {:.3} m RMS", f.formed_rms_m),
    ));
    levels.push((f.formed_rms_m, THRESHOLD));
    let listed: Vec<(usize, u32)> = scene.robots.iter().map(|r| (r.index, r.id)).collect();
    legend.extend(robot_entries(&listed, n));
    time_chart(
        scene,
        TimeChart {
            name: CIRCLE,
            title: format!("{}: the fitted circle", scene.run.topology.name),
            note: Some(
                "the geometric least-squares circle through the true positions: its radius, the team's RMS distance to it, each robot's distance from its centre"
                    .into(),
            ),
            y_desc: "distance (m)",
            curves,
            levels,
            legend,
        },
    )
}

/// `separation.png`: the closest approach of two robots' centres, with the
/// distances at which their bodies touch.
pub(super) fn separation(scene: &Scene) -> Outcome {
    if scene.robots.len() < 2 {
        return skipped(SEPARATION, "one robot: no pair");
    }
    let points = scene.closest_approach();
    if points.is_empty() {
        return skipped(SEPARATION, "no world state has two robots");
    }
    let mut legend = vec![(Swatch::Line(BLACK, 2), "closest two centres".to_string())];
    let contacts = scene.contact_distances();
    let one_size = scene
        .robots
        .windows(2)
        .all(|w| w[0].body_radius_m == w[1].body_radius_m);
    for d in &contacts {
        let label = if one_size {
            format!("contact: 2 r = {d:.3} m")
        } else {
            format!("contact: r_i + r_j = {d:.3} m")
        };
        legend.push((Swatch::Dashed(CONTACT), label));
    }
    let note = if contacts.is_empty() {
        Some("point robots: no bodies to touch".to_string())
    } else {
        Some("bodies touch when centres are their two radii apart".to_string())
    };
    time_chart(
        scene,
        TimeChart {
            name: SEPARATION,
            title: format!(
                "{}: closest approach of two robots",
                scene.run.topology.name
            ),
            note,
            y_desc: "distance between centres (m)",
            curves: vec![Curve {
                points,
                colour: BLACK,
                width: 2,
                dashed: false,
            }],
            levels: contacts.into_iter().map(|d| (d, CONTACT)).collect(),
            legend,
        },
    )
}

/// `error.png`: each robot's estimation error against the truth of the nearest state.
pub(super) fn error(scene: &Scene) -> Outcome {
    if !scene.has_estimates() {
        return skipped(ERROR, "no pose estimates");
    }
    let n = scene.robots.len();
    let mut curves = Vec::new();
    let mut listed = Vec::new();
    for r in &scene.robots {
        let points = scene.errors(r.id);
        if points.is_empty() {
            continue;
        }
        let colour = robot_colour(r.index, n);
        curves.push(Curve {
            points,
            colour,
            width: 2,
            dashed: false,
        });
        listed.push((r.index, r.id));
    }
    if curves.is_empty() {
        return skipped(ERROR, "no estimate has a true pose to compare with");
    }
    time_chart(
        scene,
        TimeChart {
            name: ERROR,
            title: format!("{}: estimation error", scene.run.topology.name),
            note: Some("estimate to true position, at the nearest world state".into()),
            y_desc: "estimation error (m)",
            curves,
            levels: Vec::new(),
            legend: robot_entries(&listed, n),
        },
    )
}

fn time_chart(scene: &Scene, c: TimeChart) -> Outcome {
    let name = c.name;
    let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let all = || c.curves.iter().flat_map(|k| k.points.iter().filter(finite));
    let (mut t0, mut t1) = (scene.first().t_s, scene.last().t_s);
    let mut top = 0.0f64;
    for &(t, y) in all() {
        (t0, t1, top) = (t0.min(t), t1.max(t), top.max(y));
    }
    for (y, _) in &c.levels {
        top = top.max(*y);
    }
    if t1 - t0 <= 0.0 {
        (t0, t1) = (t0 - 0.5, t1 + 0.5);
    }
    // Every point is then inside the chart: the data are sane (`data::MAX_COORD_M`).
    let top = match top * 1.08 {
        top if top > 0.0 && top.is_finite() => top,
        _ => 1.0,
    };
    Ok(Ok(picture(name, SIZE, |root| {
        let body = titled(root, name, &c.title, c.note.as_deref())?;
        let (w, h) = body.dim_in_pixel();
        let legend = Legend::down(c.legend.clone(), h);
        let (plot, side) = body.split_horizontally(w.saturating_sub(legend.size().0));
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .x_label_area_size(46)
            .y_label_area_size(66)
            .build_cartesian_2d(t0..t1, 0.0..top)
            .map_err(fail(name))?;
        mesh(&mut chart, name, "simulated time (s)", c.y_desc, 15.0)?;
        let area = chart.plotting_area();
        let (columns, _) = area.dim_in_pixel();
        for (y, colour) in &c.levels {
            area.draw(&DashedPathElement::new(
                vec![(t0, *y), (t1, *y)],
                10,
                6,
                colour.stroke_width(2),
            ))
            .map_err(fail(name))?;
        }
        for curve in &c.curves {
            let points: Vec<(f64, f64)> = curve.points.iter().filter(finite).copied().collect();
            let points = envelope(&points, (t0, t1), columns);
            let style = curve.colour.stroke_width(curve.width);
            if curve.dashed {
                area.draw(&DashedPathElement::new(points, 8, 5, style))
            } else {
                area.draw(&PathElement::new(points, style))
            }
            .map_err(fail(name))?;
        }
        legend.draw(&side, name)?;
        Ok::<(), PlotError>(())
    })?))
}

/// At most four points per pixel column (the first, lowest, highest and last of the
/// column, in their order): the curve looks the same, its peaks kept, and an hour
/// at 1 kHz is not half a million line segments.
fn envelope(points: &[(f64, f64)], (t0, t1): (f64, f64), columns: u32) -> Vec<(f64, f64)> {
    let columns = columns.max(1) as usize;
    if points.len() <= 4 * columns {
        return points.to_vec();
    }
    let column = |t: f64| ((t - t0) / (t1 - t0) * columns as f64).floor() as i64;
    let mut kept = Vec::with_capacity(4 * columns + 4);
    let mut start = 0;
    while start < points.len() {
        let c = column(points[start].0);
        let end = start
            + points[start..]
                .iter()
                .take_while(|p| column(p.0) == c)
                .count();
        let bucket = &points[start..end];
        let lowest = bucket
            .iter()
            .enumerate()
            .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
        let highest = bucket
            .iter()
            .enumerate()
            .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
        let mut picks: Vec<usize> = vec![0, bucket.len() - 1];
        picks.extend(lowest.map(|(i, _)| i));
        picks.extend(highest.map(|(i, _)| i));
        picks.sort_unstable();
        picks.dedup();
        kept.extend(picks.into_iter().map(|i| bucket[i]));
        start = end;
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_envelope_keeps_each_columns_ends_and_extremes_in_order() {
        let points: Vec<(f64, f64)> = (0..1000)
            .map(|i| {
                (
                    i as f64 / 1000.0,
                    if i == 437 { 9.0 } else { (i % 7) as f64 },
                )
            })
            .collect();
        let kept = envelope(&points, (0.0, 1.0), 10);
        assert!(kept.len() <= 40, "{}", kept.len());
        assert!(kept.contains(&(0.437, 9.0)));
        assert_eq!(kept.first(), points.first());
        assert_eq!(kept.last(), points.last());
        assert!(kept.windows(2).all(|w| w[0].0 < w[1].0));
        let few = &points[..30];
        assert_eq!(envelope(few, (0.0, 1.0), 10), few);
    }
}
