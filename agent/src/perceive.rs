//! From a robot's range rings to the other robots' positions, in its own odometry
//! frame (seed 000's robots have no common frame and do not communicate).
//!
//! A beam returns the distance from the rim to the nearest surface inside its cone.
//! For a disc, that distance is the same (its nearest point) for every axis that
//! keeps the disc's nearest point inside the cone: a flat run of readings centred
//! on the disc's bearing, a cone wide. So a robot is placed at the middle of the
//! flat run around a cluster's smallest reading, `2 r_o + r_min` from the centre
//! (the sensor sits on the rim; the other's centre is a radius behind its surface).
//! A fixed 16-beam ring samples bearings 22.5 deg apart; the turret's sweep fills the
//! gaps, so that a robot still for one sweep brackets each flat run closely.
//!
//! A cluster wider than any disc at its range can look (a wall, or robots side by
//! side that the ring cannot tell apart) is not taken for a robot: seed 000's field
//! is "obstacle-free", and a robot mistaken for a wall is missed, not misplaced.

use nalgebra::{Isometry2, Point2, Vector2};
use std::f64::consts::TAU;

/// One reading of one beam: the beam's axis in the odometry frame, and its range
/// from the rim (infinite: no echo).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The axis's angle in the odometry frame.
    pub bearing: f64,
    /// Rim to the nearest surface in the cone (metres); infinite for no echo.
    pub range: f64,
}

/// The ring a sample came from, as far as making out robots needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingShape {
    /// Beams evenly spaced around the turret.
    pub beams: u32,
    /// Half the cone.
    pub half_angle_rad: f64,
    /// Standard deviation of a reading as a fraction of its range.
    pub noise: f64,
}

/// What a scan made out.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Seen {
    /// The robots' centres in the odometry frame.
    pub robots: Vec<Point2<f64>>,
    /// Clusters not taken for a robot (too wide).
    pub rejected: usize,
}

/// The robots in `samples` (one ring's readings over a sweep, taken from `centre`),
/// robots being discs of `radius`.
pub fn robots(samples: &[Sample], ring: RingShape, centre: Point2<f64>, radius: f64) -> Seen {
    let mut s: Vec<Sample> = samples
        .iter()
        .filter(|x| x.bearing.is_finite() && !x.range.is_nan())
        .map(|x| Sample {
            bearing: x.bearing.rem_euclid(TAU),
            range: x.range,
        })
        .collect();
    s.sort_by(|a, b| a.bearing.total_cmp(&b.bearing));
    let mut seen = Seen::default();
    if s.is_empty() {
        return seen;
    }
    let gap = TAU / f64::from(ring.beams.max(1));
    // The scan's resolution: the typical step between neighbouring distinct
    // bearings (a sweep there and back reads each bearing twice).
    let mut steps: Vec<f64> = (0..s.len())
        .map(|i| (s[(i + 1) % s.len()].bearing - s[i].bearing).rem_euclid(TAU))
        .filter(|d| *d > 1e-6)
        .collect();
    steps.sort_by(f64::total_cmp);
    let resolution = steps.get(steps.len() / 2).copied().unwrap_or(gap).min(gap);
    // Two neighbouring readings belong to one surface if they are close in bearing
    // and in range; a disc's readings change smoothly from beam to beam.
    let joined = |a: &Sample, b: &Sample, db: f64| {
        a.range.is_finite() && b.range.is_finite() && db < gap && (a.range - b.range).abs() < radius
    };
    // Start the clusters after a break, so that one across 0 rad stays whole.
    let n = s.len();
    let start = (0..n).find(|&i| {
        let prev = &s[(i + n - 1) % n];
        let db = (s[i].bearing - prev.bearing).rem_euclid(TAU);
        !joined(prev, &s[i], db)
    });
    let Some(start) = start else {
        // One surface all round: a robot inside a ring of others, or a wall about it.
        seen.rejected += 1;
        return seen;
    };
    let mut cluster: Vec<Sample> = Vec::new();
    // The reading just before the cluster (in bearing), and after it.
    let mut before = f64::INFINITY;
    for k in 0..n {
        let i = (start + k) % n;
        let x = s[i];
        if let Some(last) = cluster.last() {
            let db = (x.bearing - last.bearing).rem_euclid(TAU);
            if !joined(last, &x, db) {
                let sides = (before, x.range);
                judge(&cluster, sides, ring, resolution, centre, radius, &mut seen);
                before = last.range;
                cluster.clear();
            }
        } else if !x.range.is_finite() {
            before = x.range;
        }
        if x.range.is_finite() {
            // Bearings unwrapped along the cluster.
            let b = match cluster.last() {
                Some(last) => last.bearing + (x.bearing - last.bearing).rem_euclid(TAU),
                None => x.bearing,
            };
            cluster.push(Sample {
                bearing: b,
                range: x.range,
            });
        }
    }
    let after = s[start].range;
    judge(
        &cluster,
        (before, after),
        ring,
        resolution,
        centre,
        radius,
        &mut seen,
    );
    seen
}

/// The robots in one cluster of neighbouring readings, or its rejection.
///
/// A disc looks flat over exactly the cone's width (every axis within half a cone
/// of its centre finds its nearest point), and beyond, on each side, its readings
/// climb for at most its angular half-size seen from there, then stop. So a cluster
/// is cut into flat runs (readings within the noise of each other), and a run is a
/// robot if it is at least half a cone wide, no nearer than the runs beside it, and
/// the readings climbing away from it on either side stop within a disc's half-size
/// (or meet another robot's flat run): a wall is flat over the cone too but climbs
/// much farther, and a piece of a wall seen slantwise (its readings climb too fast
/// to join the rest) is a reading or two with no flat run. In a crowd a nearer robot
/// hides a flank: the flat run then ends next to a nearer reading, and its other
/// edge, half a cone from the centre's bearing, places it. Slack: the scan's
/// resolution, and three standard deviations of the noise.
fn judge(
    cluster: &[Sample],
    (before, after): (f64, f64),
    ring: RingShape,
    resolution: f64,
    centre: Point2<f64>,
    radius: f64,
    seen: &mut Seen,
) {
    let m = cluster.len();
    if m == 0 {
        return;
    }
    let step = resolution;
    let cone = 2.0 * ring.half_angle_rad;
    let h = ring.half_angle_rad;
    let slack_at = |r: f64| (3.0 * ring.noise * r).max(0.0127);
    // Flat runs: from the smallest reading not in a run yet, every neighbour within
    // the noise of it; [start, end] inclusive and the smallest reading, in order of
    // bearing.
    let mut in_run = vec![false; m];
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| cluster[a].range.total_cmp(&cluster[b].range));
    let mut runs: Vec<(usize, usize, f64)> = Vec::new();
    for &seed in &order {
        if in_run[seed] {
            continue;
        }
        let r_min = cluster[seed].range;
        let top = r_min + slack_at(r_min);
        let (mut lo, mut hi) = (seed, seed);
        while lo > 0 && !in_run[lo - 1] && cluster[lo - 1].range <= top {
            lo -= 1;
        }
        while hi + 1 < m && !in_run[hi + 1] && cluster[hi + 1].range <= top {
            hi += 1;
        }
        for t in &mut in_run[lo..=hi] {
            *t = true;
        }
        runs.push((lo, hi, r_min));
    }
    runs.sort_by_key(|r| r.0);
    let wide = |&(a, b, _): &(usize, usize, f64)| {
        cluster[b].bearing - cluster[a].bearing >= 0.5 * cone - step
    };
    for (k, run) in runs.iter().enumerate() {
        let &(lo, hi, r_min) = run;
        if !wide(run) {
            continue;
        }
        // Beside a nearer wide run of its own cluster, it is that one's flank.
        let flank_of = |j: usize| wide(&runs[j]) && runs[j].2 < r_min;
        if (k > 0 && flank_of(k - 1)) || (k + 1 < runs.len() && flank_of(k + 1)) {
            continue;
        }
        let left = if k == 0 { before } else { runs[k - 1].2 };
        let right = if k + 1 == runs.len() {
            after
        } else {
            runs[k + 1].2
        };
        let hidden_low = left < r_min;
        let hidden_high = right < r_min;
        let d_centre = 2.0 * radius + r_min;
        let half = (radius / d_centre).clamp(0.0, 1.0).asin();
        let flank = half + 2.0 * step;
        // How far the readings climb away from the run on each side.
        let climb = |dir: isize| -> f64 {
            let (mut idx, mut last) = (if dir < 0 { lo } else { hi }, r_min);
            let edge = cluster[idx].bearing;
            let mut far = edge;
            loop {
                let next = idx as isize + dir;
                if next < 0 || next as usize >= m {
                    break;
                }
                let n = next as usize;
                // Into a nearer robot's flat run: this flank ends there. (A wall's
                // next stretch is farther: the climb goes on through it.)
                let r = cluster[n].range;
                let nearer_run = runs
                    .iter()
                    .any(|q| wide(q) && q.0 <= n && n <= q.1 && q.2 < last);
                if nearer_run || r < last - slack_at(last) {
                    break;
                }
                (idx, last, far) = (n, r.max(last), cluster[n].bearing);
            }
            (far - edge).abs()
        };
        let flat_width = cluster[hi].bearing - cluster[lo].bearing;
        let walled = (!hidden_low && climb(-1) > flank) || (!hidden_high && climb(1) > flank);
        if walled || flat_width > cone + 4.0 * step {
            seen.rejected += 1;
            continue;
        }
        let bearing = if flat_width >= cone - 2.0 * step || hidden_low == hidden_high {
            0.5 * (cluster[lo].bearing + cluster[hi].bearing)
        } else if hidden_low {
            cluster[hi].bearing - h
        } else {
            cluster[lo].bearing + h
        };
        seen.robots
            .push(centre + Vector2::new(bearing.cos(), bearing.sin()) * d_centre);
    }
    if !runs.iter().any(wide) {
        seen.rejected += 1;
    }
}

/// Joins what two rings made out: `b`'s robots not within `radius` of one of `a`'s.
pub fn merge(mut a: Seen, b: Seen, radius: f64) -> Seen {
    for p in b.robots {
        if a.robots.iter().all(|q| (q - p).norm() >= radius) {
            a.robots.push(p);
        }
    }
    a.rejected += b.rejected;
    a
}

/// The samples of one cast: beam `k` of `beams` at `turret + k 2pi/beams` from the
/// robot's heading in `pose`.
pub fn samples_of(pose: &Isometry2<f64>, turret: f64, ranges: &[f32], out: &mut Vec<Sample>) {
    let heading = pose.rotation.angle();
    let n = ranges.len().max(1) as f64;
    for (k, r) in ranges.iter().enumerate() {
        out.push(Sample {
            bearing: heading + turret + TAU * k as f64 / n,
            range: f64::from(*r),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.2286;

    /// The reading of a beam along `bearing` from the rim of a robot at `me` towards a
    /// disc at `c` (the cone's exact nearest point: the disc's own nearest point when
    /// it is inside the cone, else along the cone's edges).
    fn reading(me: Point2<f64>, bearing: f64, half: f64, c: Point2<f64>) -> f64 {
        let u = Vector2::new(bearing.cos(), bearing.sin());
        let o = me + u * R;
        let d = c - o;
        let dist = d.norm();
        let off = (d.dot(&u) / dist).clamp(-1.0, 1.0).acos();
        let surface = dist - R;
        if off <= half {
            return surface;
        }
        // Along the cone's edge nearest the disc.
        let delta = off - half;
        let along = dist * delta.cos();
        let perp = dist * delta.sin();
        if along <= 0.0 || perp > R {
            return f64::INFINITY;
        }
        along - (R * R - perp * perp).sqrt()
    }

    fn sweep(me: Point2<f64>, discs: &[Point2<f64>], ring: RingShape, steps: usize) -> Vec<Sample> {
        let mut out = Vec::new();
        let spacing = TAU / f64::from(ring.beams);
        for s in 0..steps {
            let turret = spacing * s as f64 / steps as f64;
            for k in 0..ring.beams {
                let b = turret + spacing * f64::from(k);
                let r = discs
                    .iter()
                    .map(|c| reading(me, b, ring.half_angle_rad, *c))
                    .fold(f64::INFINITY, f64::min);
                out.push(Sample {
                    bearing: b,
                    range: r,
                });
            }
        }
        out
    }

    const SONAR: RingShape = RingShape {
        beams: 16,
        half_angle_rad: 12.5 * std::f64::consts::PI / 180.0,
        noise: 0.0,
    };

    #[test]
    fn a_swept_ring_places_robots_within_a_few_centimetres() {
        let me = Point2::new(0.0, 0.0);
        let discs = [
            Point2::new(2.54, 0.3),
            Point2::new(-1.0, 1.2),
            Point2::new(0.2, -0.9),
        ];
        // Five turret positions across a beam spacing (the default sweep at 50 ms).
        let seen = robots(&sweep(me, &discs, SONAR, 5), SONAR, me, R);
        assert_eq!(seen.robots.len(), 3, "{seen:?}");
        for d in discs {
            let err = seen
                .robots
                .iter()
                .map(|p| (p - d).norm())
                .fold(f64::INFINITY, f64::min);
            // 100 in away: within about 2 in.
            assert!(err < 0.06, "{d}: {err} in {seen:?}");
        }
        // A fixed ring (no sweep) places the far one only to its beam's spacing.
        let fixed = robots(&sweep(me, &discs, SONAR, 1), SONAR, me, R);
        let err = fixed
            .robots
            .iter()
            .map(|p| (p - discs[0]).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(err < 0.6, "{err}");
    }

    #[test]
    fn a_robot_hidden_behind_a_nearer_one_is_not_seen() {
        let me = Point2::new(0.0, 0.0);
        let discs = [Point2::new(1.0, 0.0), Point2::new(2.5, 0.0)];
        let seen = robots(&sweep(me, &discs, SONAR, 5), SONAR, me, R);
        assert_eq!(seen.robots.len(), 1, "{seen:?}");
        assert!((seen.robots[0] - discs[0]).norm() < 0.03);
    }

    #[test]
    fn a_wall_is_not_taken_for_a_robot() {
        // A wall 1 m away along x = 1: every beam within 80 deg of it echoes.
        let me = Point2::new(0.0, 0.0);
        let mut s = Vec::new();
        for i in 0..80 {
            let b = (i as f64 - 40.0) * 2f64.to_radians();
            let off = (b.abs() - SONAR.half_angle_rad).max(0.0);
            s.push(Sample {
                bearing: b,
                range: (1.0 - R * b.cos()) / off.cos(),
            });
        }
        let seen = robots(&s, SONAR, me, R);
        assert!(seen.robots.is_empty() && seen.rejected == 1, "{seen:?}");
    }

    #[test]
    fn no_echo_and_bad_samples_give_nothing_and_never_panic() {
        let me = Point2::new(0.0, 0.0);
        assert_eq!(robots(&[], SONAR, me, R), Seen::default());
        let s = [
            Sample {
                bearing: 0.0,
                range: f64::INFINITY,
            },
            Sample {
                bearing: f64::NAN,
                range: 1.0,
            },
            Sample {
                bearing: 1.0,
                range: f64::NAN,
            },
        ];
        assert!(robots(&s, SONAR, me, R).robots.is_empty());
    }

    #[test]
    fn a_cluster_across_zero_radians_is_one_robot() {
        let me = Point2::new(0.0, 0.0);
        let disc = Point2::new(1.5, 0.01);
        let seen = robots(&sweep(me, &[disc], SONAR, 5), SONAR, me, R);
        assert_eq!(seen.robots.len(), 1, "{seen:?}");
        assert!((seen.robots[0] - disc).norm() < 0.03);
    }

    #[test]
    fn two_robots_side_by_side_at_one_range_are_two_robots() {
        let me = Point2::new(0.0, 0.0);
        // 1 m away, 0.5 m apart (their bodies 4 cm apart): one cluster, two flat runs.
        let discs = [Point2::new(1.0, 0.25), Point2::new(1.0, -0.25)];
        let seen = robots(&sweep(me, &discs, SONAR, 5), SONAR, me, R);
        assert_eq!(seen.robots.len(), 2, "{seen:?}");
        for d in discs {
            let err = seen
                .robots
                .iter()
                .map(|p| (p - d).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(err < 0.08, "{d}: {err} in {seen:?}");
        }
    }

    #[test]
    fn a_robot_half_hidden_by_a_nearer_one_is_placed_by_its_free_edge() {
        let me = Point2::new(0.0, 0.0);
        // The far one's right flank behind the near one.
        let discs = [Point2::new(0.86, -0.51), Point2::new(2.0, 0.0)];
        let seen = robots(&sweep(me, &discs, SONAR, 5), SONAR, me, R);
        let err = seen
            .robots
            .iter()
            .map(|p| (p - discs[1]).norm())
            .fold(f64::INFINITY, f64::min);
        // One edge places it: to within the sweep's step (4.5 deg) at its 2 m.
        let step = (22.5f64 / 5.0).to_radians();
        assert!(err < 2.0 * step.tan(), "{err} in {seen:?}");
    }

    #[test]
    fn a_slantwise_piece_of_wall_is_not_taken_for_a_robot() {
        // A swept scan (80 bearings) with no echo but six readings climbing 0.3 m a
        // sample: a wall seen at a slant, each reading its own cluster.
        let me = Point2::new(0.0, 0.0);
        let step = TAU / 80.0;
        let s: Vec<Sample> = (0..80)
            .map(|i| Sample {
                bearing: step * f64::from(i),
                range: if (10..16).contains(&i) {
                    1.0 + 0.3 * f64::from(i - 10)
                } else {
                    f64::INFINITY
                },
            })
            .collect();
        let seen = robots(&s, SONAR, me, R);
        assert!(seen.robots.is_empty(), "{seen:?}");
    }

    #[test]
    fn merging_keeps_one_of_two_estimates_of_a_robot() {
        let a = Seen {
            robots: vec![Point2::new(1.0, 0.0)],
            rejected: 0,
        };
        let b = Seen {
            robots: vec![Point2::new(1.05, 0.0), Point2::new(0.0, 2.0)],
            rejected: 1,
        };
        let m = merge(a, b, R);
        assert_eq!(m.robots.len(), 2);
        assert_eq!(m.rejected, 1);
    }
}
