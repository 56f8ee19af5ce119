//! Range sensing (seed 000's Nomad 200): what one beam of a ring returns, a sonar's
//! or an infrared's cone, is the nearest surface inside its cone, another robot's
//! body or a wall. A robot behind a nearer one is not seen: the nearer one answers.
//!
//! The cone is the set of points whose bearing from the sensor is within
//! `half_angle` of the beam's axis (below 90 degrees). The distance to the nearest
//! point of a convex body inside a convex cone is either the body's nearest point,
//! when that lies in the cone, or lies on one of the cone's two edges (the minimum of
//! a convex function over the intersection of two convex sets is at the free
//! minimum or on the boundary of the constraint): so a disc or a segment takes the
//! free nearest point and the two edge rays, no sampling. The tests check it
//! against a brute force over points of the body.

use nalgebra::{Point2, Vector2};

/// One beam: where it starts, where it points, how wide and how far it sees.
/// Made by [`Beam::new`], which also works out its cone's cosine and edges once
/// (a ring's cast tests each beam against many bodies and walls): change a beam
/// by making another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beam {
    /// The sensor, on the robot's rim.
    pub origin: Point2<f64>,
    /// Unit vector along the cone's axis.
    pub axis: Vector2<f64>,
    /// Half the cone's opening, in (0, pi/2).
    pub half_angle_rad: f64,
    /// Nothing farther answers.
    pub max_m: f64,
    cos_half: f64,
    edges: [Vector2<f64>; 2],
}

impl Beam {
    /// A beam from `origin` along `bearing_rad` (world frame).
    pub fn new(origin: Point2<f64>, bearing_rad: f64, half_angle_rad: f64, max_m: f64) -> Beam {
        let (s, c) = bearing_rad.sin_cos();
        let a = Vector2::new(c, s);
        let (sh, ch) = half_angle_rad.sin_cos();
        Beam {
            origin,
            axis: a,
            half_angle_rad,
            max_m,
            cos_half: ch,
            edges: [
                Vector2::new(a.x * ch - a.y * sh, a.x * sh + a.y * ch),
                Vector2::new(a.x * ch + a.y * sh, -a.x * sh + a.y * ch),
            ],
        }
    }

    /// Whether `p` lies inside the cone (its apex counts as inside).
    pub fn contains(&self, p: Point2<f64>) -> bool {
        let rel = p - self.origin;
        let n = rel.norm();
        n == 0.0 || rel.dot(&self.axis) >= n * self.cos_half - 1e-12 * n
    }

    /// The cone's two edges, as unit vectors.
    fn edges(&self) -> [Vector2<f64>; 2] {
        self.edges
    }

    fn within(&self, d: f64) -> Option<f64> {
        (d <= self.max_m).then_some(d)
    }

    /// The distance to the nearest point of the disc (`centre`, `radius`) inside the
    /// cone, if there is one within range; 0 when the sensor is inside the disc.
    pub fn to_disc(&self, centre: Point2<f64>, radius: f64) -> Option<f64> {
        let rel = centre - self.origin;
        let dist = rel.norm();
        if dist <= radius {
            return Some(0.0);
        }
        // The disc's nearest point lies on the line to its centre.
        if self.contains(centre) {
            return self.within(dist - radius);
        }
        let c = dist * dist - radius * radius;
        let hit = |d: Vector2<f64>| {
            let b = rel.dot(&d);
            let disc = b * b - c;
            (b > 0.0 && disc >= 0.0).then(|| b - disc.sqrt())
        };
        let [l, r] = self.edges();
        let nearest = match (hit(l), hit(r)) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        nearest.and_then(|d| self.within(d))
    }

    /// The distance to the nearest point of the segment `a`..`b` inside the cone, if
    /// there is one within range.
    pub fn to_segment(&self, a: Point2<f64>, b: Point2<f64>) -> Option<f64> {
        let o = self.origin;
        let ab = b - a;
        let len2 = ab.norm_squared();
        let t = if len2 > 0.0 {
            ((o - a).dot(&ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = a + ab * t;
        if self.contains(q) {
            return self.within((q - o).norm());
        }
        // The part of the segment inside the cone ends at an endpoint inside it or
        // where an edge crosses it: the nearest point of that part is one of these.
        let mut best: Option<f64> = None;
        let mut take = |d: f64| best = Some(best.map_or(d, |x: f64| x.min(d)));
        for p in [a, b] {
            if self.contains(p) {
                take((p - o).norm());
            }
        }
        for e in self.edges() {
            // o + s e = a + u ab, s >= 0, u in [0, 1].
            let den = e.x * (-ab.y) - e.y * (-ab.x);
            if den.abs() < 1e-15 {
                continue;
            }
            let w = a - o;
            let s = (w.x * (-ab.y) - w.y * (-ab.x)) / den;
            let u = (e.x * w.y - e.y * w.x) / den;
            if s >= 0.0 && (0.0..=1.0).contains(&u) {
                take(s);
            }
        }
        best.and_then(|d| self.within(d))
    }

    /// The distance to the nearest wall of the box `min`..`max` (from inside) in the
    /// cone, if within range.
    pub fn to_walls(&self, min: Point2<f64>, max: Point2<f64>) -> Option<f64> {
        let corners = [
            min,
            Point2::new(max.x, min.y),
            max,
            Point2::new(min.x, max.y),
        ];
        (0..4)
            .filter_map(|i| self.to_segment(corners[i], corners[(i + 1) % 4]))
            .reduce(f64::min)
    }
}

/// [`Ring::cast_pruned`]'s scratch space, kept between casts.
#[derive(Debug, Clone, Default)]
pub struct CastScratch {
    beams: Vec<Beam>,
    /// The bodies' centre distances and indices, nearest first.
    order: Vec<(f64, u32)>,
}

/// A ring of beams around a robot's rim, evenly spaced: beam `k` points at
/// `first_rad + k 2 pi / beams` from the robot's heading (the Nomad 200's 16 sonars,
/// 22.5 degrees apart, or its 16 infrared sensors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ring {
    /// How many beams, evenly spaced.
    pub beams: usize,
    /// Bearing of beam 0 from the heading.
    pub first_rad: f64,
    /// Half of each beam's cone.
    pub half_angle_rad: f64,
    /// Nothing farther answers.
    pub max_m: f64,
}

impl Ring {
    /// Beam `k` of a robot at `(centre, heading_rad)`, the sensors on its rim at
    /// `rim_m` from the centre.
    pub fn beam(&self, centre: Point2<f64>, heading_rad: f64, rim_m: f64, k: usize) -> Beam {
        let bearing =
            heading_rad + self.first_rad + k as f64 * std::f64::consts::TAU / self.beams as f64;
        let (s, c) = bearing.sin_cos();
        Beam::new(
            centre + Vector2::new(c, s) * rim_m,
            bearing,
            self.half_angle_rad,
            self.max_m,
        )
    }

    /// Every beam's reading into `out` (cleared first): the nearest of the discs
    /// `bodies` (centre, radius; the robot's own left out by the caller) and the
    /// walls of the box `walls`, or `None` where nothing is within range.
    pub fn cast(
        &self,
        centre: Point2<f64>,
        heading_rad: f64,
        rim_m: f64,
        bodies: &[(Point2<f64>, f64)],
        walls: (Point2<f64>, Point2<f64>),
        out: &mut Vec<Option<f64>>,
    ) {
        out.clear();
        for k in 0..self.beams {
            let beam = self.beam(centre, heading_rad, rim_m, k);
            let nearest = bodies
                .iter()
                .filter_map(|&(c, r)| beam.to_disc(c, r))
                .chain(beam.to_walls(walls.0, walls.1))
                .reduce(f64::min);
            out.push(nearest);
        }
    }

    /// [`Self::cast`], the same readings to the bit, for less: the world's cast.
    ///
    /// * Each wall is tested only if its line is within the rim and the range
    ///   of the centre.
    /// * Each body is tested only against the beams it can reach: every point
    ///   of beam `k`'s cone lies at a bearing (from the robot's centre) within
    ///   its half-angle of the beam's own, being the rim point plus a vector
    ///   inside the cone; a disc at distance `D` spans the bearings within
    ///   `asin(r / D)` of its centre's.
    /// * Bodies are taken nearest first, and none is tested against a beam
    ///   that already has a reading nearer than the body can be (`D - rim -
    ///   r`); once every beam has, the rest are not looked at. In a crowd the
    ///   nearest few hide everything behind them.
    #[allow(clippy::too_many_arguments)]
    pub fn cast_pruned(
        &self,
        centre: Point2<f64>,
        heading_rad: f64,
        rim_m: f64,
        bodies: &[(Point2<f64>, f64)],
        walls: (Point2<f64>, Point2<f64>),
        scratch: &mut CastScratch,
        out: &mut Vec<Option<f64>>,
    ) {
        use std::f64::consts::{FRAC_PI_2, TAU};
        out.clear();
        let beams = &mut scratch.beams;
        beams.clear();
        if self.beams == 0 {
            return;
        }
        beams.extend((0..self.beams).map(|k| self.beam(centre, heading_rad, rim_m, k)));
        out.resize(self.beams, None);
        let take = |out: &mut Vec<Option<f64>>, k: usize, d: Option<f64>| {
            if let Some(d) = d {
                out[k] = Some(out[k].map_or(d, |b: f64| b.min(d)));
            }
        };
        // The walls first: near one, they close many beams at once.
        let reach = rim_m + self.max_m;
        let (min, max) = walls;
        let corners = [
            min,
            Point2::new(max.x, min.y),
            max,
            Point2::new(min.x, max.y),
        ];
        let near = [
            centre.y - min.y <= reach,
            max.x - centre.x <= reach,
            max.y - centre.y <= reach,
            centre.x - min.x <= reach,
        ];
        for side in 0..4 {
            if near[side] {
                let (a, b) = (corners[side], corners[(side + 1) % 4]);
                for (k, beam) in beams.iter().enumerate() {
                    take(out, k, beam.to_segment(a, b));
                }
            }
        }
        // A beam is open while a body at `bound` could still answer it nearer
        // than what it has (slack for rounding: a test too many is harmless).
        const SLACK_M: f64 = 1e-9;
        let open = |out: &[Option<f64>], k: usize, bound: f64| {
            bound - SLACK_M <= out[k].unwrap_or(self.max_m)
        };
        let order = &mut scratch.order;
        order.clear();
        order.extend(bodies.iter().enumerate().map(|(j, &(c, _))| {
            let dist = (c - centre).norm();
            (dist, j as u32)
        }));
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let spacing = TAU / self.beams as f64;
        let first = heading_rad + self.first_rad;
        let all_beams = self.half_angle_rad >= FRAC_PI_2;
        let widest_body = bodies.iter().map(|b| b.1).fold(0.0, f64::max);
        for &(dist, j) in order.iter() {
            // Every body from here on is at least `dist - rim - widest` off:
            // once no beam is open to that, none can answer nearer.
            let floor = dist - rim_m - widest_body;
            let widest_open = out
                .iter()
                .map(|d| d.unwrap_or(self.max_m))
                .fold(0.0, f64::max);
            if floor - SLACK_M > widest_open {
                break;
            }
            let (c, r) = bodies[j as usize];
            let bound = dist - rim_m - r;
            if dist <= r || !dist.is_finite() || all_beams {
                for (k, beam) in beams.iter().enumerate() {
                    take(out, k, beam.to_disc(c, r));
                }
                continue;
            }
            let span = self.half_angle_rad + (r / dist).min(1.0).asin() + 1e-9;
            let half = span / spacing;
            if 2.0 * half + 1.0 >= self.beams as f64 {
                for (k, beam) in beams.iter().enumerate() {
                    if open(out, k, bound) {
                        take(out, k, beam.to_disc(c, r));
                    }
                }
                continue;
            }
            let rel = c - centre;
            let at = (rel.y.atan2(rel.x) - first).rem_euclid(TAU) / spacing;
            let (lo, hi) = ((at - half).ceil() as i64, (at + half).floor() as i64);
            for k in lo..=hi {
                let k = k.rem_euclid(self.beams as i64) as usize;
                if open(out, k, bound) {
                    take(out, k, beams[k].to_disc(c, r));
                }
            }
        }
    }

    /// How far from a robot's centre a body can be and still answer: what a
    /// broad-phase query must reach, for bodies of radius at most `body_m`.
    pub fn reach(&self, rim_m: f64, body_m: f64) -> f64 {
        rim_m + self.max_m + body_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The nearest of many points of the body inside the cone: what the exact
    /// answers must agree with to the sampling's resolution.
    fn brute(beam: &Beam, points: impl Iterator<Item = Point2<f64>>) -> Option<f64> {
        points
            .filter(|p| beam.contains(*p))
            .map(|p| (p - beam.origin).norm())
            .filter(|d| *d <= beam.max_m)
            .reduce(f64::min)
    }

    fn disc_points(c: Point2<f64>, r: f64) -> impl Iterator<Item = Point2<f64>> {
        (0..=200).flat_map(move |i| {
            (0..720).map(move |k| {
                let rho = r * i as f64 / 200.0;
                let a = 2.0 * PI * k as f64 / 720.0;
                c + Vector2::new(rho * a.cos(), rho * a.sin())
            })
        })
    }

    fn segment_points(a: Point2<f64>, b: Point2<f64>) -> impl Iterator<Item = Point2<f64>> {
        (0..=20_000).map(move |i| a + (b - a) * (i as f64 / 20_000.0))
    }

    fn agree(exact: Option<f64>, sampled: Option<f64>, tol: f64, what: &str) {
        match (exact, sampled) {
            (Some(e), Some(s)) => assert!(
                e <= s + 1e-9 && s - e <= tol,
                "{what}: exact {e}, sampled {s}"
            ),
            // A sliver of the body inside the cone can fall between samples.
            (Some(e), None) => assert!(tol > 0.0, "{what}: exact {e}, no sample inside"),
            (None, Some(s)) => panic!("{what}: no answer, but a point at {s} is inside"),
            (None, None) => {}
        }
    }

    #[test]
    fn a_disc_answers_its_nearest_point_inside_the_cone() {
        // A sonar of the Nomad's ring: 22.5 degree spacing, a cone of about 25
        // degrees, 6.5 m.
        let half = 12.5_f64.to_radians();
        let mut cases = 0;
        for k in 0..36 {
            let bearing = k as f64 * 10_f64.to_radians();
            let beam = Beam::new(Point2::new(0.3, -0.2), bearing, half, 6.5);
            for (cx, cy, r) in [
                (2.0, 0.0, 0.23),
                (1.0, 1.0, 0.23),
                (0.0, 3.0, 0.5),
                (-2.0, -0.5, 0.23),
                (0.5, -0.1, 0.23),
                (5.0, 4.0, 1.0),
            ] {
                let c = Point2::new(cx, cy);
                let exact = beam.to_disc(c, r);
                agree(exact, brute(&beam, disc_points(c, r)), 0.01, "disc");
                cases += usize::from(exact.is_some());
            }
        }
        assert!(cases > 20, "the cases reach the cone: {cases}");
    }

    #[test]
    fn a_disc_off_the_axis_answers_on_the_cone_edge() {
        // The centre at 20 degrees, outside a 12.5 degree cone, the body reaching in.
        let beam = Beam::new(Point2::origin(), 0.0, 12.5_f64.to_radians(), 10.0);
        let c = Point2::new(
            2.0 * 20_f64.to_radians().cos(),
            2.0 * 20_f64.to_radians().sin(),
        );
        let d = beam
            .to_disc(c, 0.4)
            .expect("the body reaches into the cone");
        assert!(d > 2.0 - 0.4, "farther than the body's nearest point: {d}");
        let hit = beam.origin + beam.edges()[0] * d;
        assert!(((hit - c).norm() - 0.4).abs() < 1e-9, "on the disc's rim");
        // Too far round: nothing.
        assert_eq!(beam.to_disc(Point2::new(0.0, 2.0), 0.4), None);
        // Behind: nothing.
        assert_eq!(beam.to_disc(Point2::new(-2.0, 0.0), 0.4), None);
        // Inside the body: touching.
        assert_eq!(beam.to_disc(Point2::new(0.1, 0.0), 0.4), Some(0.0));
    }

    #[test]
    fn a_nearer_body_is_what_the_beam_returns() {
        let beam = Beam::new(Point2::origin(), 0.0, 12.5_f64.to_radians(), 6.5);
        let near = beam.to_disc(Point2::new(1.0, 0.0), 0.23).unwrap();
        let far = beam.to_disc(Point2::new(2.0, 0.0), 0.23).unwrap();
        assert!((near - 0.77).abs() < 1e-12 && (far - 1.77).abs() < 1e-12);
        // Out of range.
        assert_eq!(beam.to_disc(Point2::new(7.0, 0.0), 0.23), None);
    }

    #[test]
    fn a_segment_answers_its_nearest_point_inside_the_cone() {
        let half = 12.5_f64.to_radians();
        let mut cases = 0;
        for k in 0..72 {
            let bearing = k as f64 * 5_f64.to_radians();
            let beam = Beam::new(Point2::new(0.4, 0.1), bearing, half, 6.5);
            for (a, b) in [
                ((2.0, -1.0), (2.0, 1.0)),
                ((-1.0, 1.5), (3.0, 2.5)),
                ((-3.0, -3.0), (-3.0, 3.0)),
                ((1.0, 0.5), (1.5, 0.6)),
                ((0.0, -2.0), (5.0, -2.0)),
            ] {
                let (a, b) = (Point2::new(a.0, a.1), Point2::new(b.0, b.1));
                let exact = beam.to_segment(a, b);
                agree(exact, brute(&beam, segment_points(a, b)), 0.002, "segment");
                cases += usize::from(exact.is_some());
            }
        }
        assert!(cases > 40, "the cases reach the cone: {cases}");
    }

    #[test]
    fn the_walls_of_the_field_answer_from_inside() {
        let (min, max) = (Point2::new(0.0, 0.0), Point2::new(4.0, 3.0));
        let half = 12.5_f64.to_radians();
        // Straight at the right wall: its perpendicular distance.
        let beam = Beam::new(Point2::new(1.0, 1.5), 0.0, half, 6.5);
        assert!((beam.to_walls(min, max).unwrap() - 3.0).abs() < 1e-12);
        // Into a corner: the nearer wall's edge of the cone.
        let beam = Beam::new(Point2::new(3.5, 2.5), 45_f64.to_radians(), half, 6.5);
        let d = beam.to_walls(min, max).unwrap();
        assert!(
            d > 0.5 && d < 0.5 / (45_f64 - 12.5).to_radians().cos() + 1e-9,
            "{d}"
        );
        // A short infrared sees no wall far off.
        let ir = Beam::new(Point2::new(2.0, 1.5), PI, half, 0.6);
        assert_eq!(ir.to_walls(min, max), None);
    }

    /// The Nomad 200's sonar ring: 16 beams, 22.5 degrees apart, about 25 degree
    /// cones, 6.5 m (255 in).
    fn sonar() -> Ring {
        Ring {
            beams: 16,
            first_rad: 0.0,
            half_angle_rad: 12.5_f64.to_radians(),
            max_m: 6.5,
        }
    }

    #[test]
    fn a_ring_sees_the_nearer_of_two_robots_in_a_row_and_the_walls_elsewhere() {
        let ring = sonar();
        let me = Point2::new(2.0, 2.0);
        let r = 0.2286; // 9 in
        let bodies = [(Point2::new(3.0, 2.0), r), (Point2::new(4.0, 2.0), r)];
        let walls = (Point2::new(0.0, 0.0), Point2::new(6.0, 5.0));
        let mut out = Vec::new();
        ring.cast(me, 0.0, r, &bodies, walls, &mut out);
        assert_eq!(out.len(), 16);
        // Beam 0 looks along the heading at the nearer robot, from the rim.
        assert!(
            (out[0].unwrap() - (1.0 - 2.0 * r)).abs() < 1e-12,
            "{:?}",
            out[0]
        );
        // Beam 8 looks back at the left wall.
        assert!((out[8].unwrap() - (2.0 - r)).abs() < 1e-12, "{:?}", out[8]);
        // Turned half a turn, the same robot is behind beam 8.
        ring.cast(me, std::f64::consts::PI, r, &bodies, walls, &mut out);
        assert!(
            (out[8].unwrap() - (1.0 - 2.0 * r)).abs() < 1e-9,
            "{:?}",
            out[8]
        );
    }

    #[test]
    fn the_pruned_cast_reads_what_the_full_one_does_to_the_bit() {
        let mut rng = swarm::rng::Stream::new(5, "world", "pruned-test");
        let (min, max) = (Point2::new(0.0, 0.0), Point2::new(12.0, 9.0));
        let mut scratch = CastScratch::default();
        let (mut full, mut pruned) = (Vec::new(), Vec::new());
        let mut seen = 0;
        for case in 0..400 {
            let ring = Ring {
                beams: [1, 3, 16, 24][case % 4],
                first_rad: 7.0 * rng.uniform(),
                half_angle_rad: (1.0 + 60.0 * rng.uniform()).to_radians(),
                max_m: [0.6, 3.0, 6.5][case % 3],
            };
            let me = Point2::new(0.5 + 11.0 * rng.uniform(), 0.5 + 8.0 * rng.uniform());
            // Bodies of every size, some touching or over the robot.
            let bodies: Vec<_> = (0..(case % 60))
                .map(|_| {
                    let c = Point2::new(12.0 * rng.uniform(), 9.0 * rng.uniform());
                    (c, 0.6 * rng.uniform().powi(2))
                })
                .collect();
            let heading = 7.0 * rng.uniform() - 3.5;
            ring.cast(me, heading, 0.23, &bodies, (min, max), &mut full);
            ring.cast_pruned(
                me,
                heading,
                0.23,
                &bodies,
                (min, max),
                &mut scratch,
                &mut pruned,
            );
            assert_eq!(full, pruned, "case {case}");
            seen += full.iter().flatten().count();
        }
        assert!(seen > 1000, "the beams met something: {seen}");
    }

    #[test]
    fn the_broad_phase_gives_a_ring_every_body_it_can_see() {
        use crate::broad_phase::Grid;
        let ring = sonar();
        let n = 300;
        let (min, max) = (Point2::new(0.0, 0.0), Point2::new(30.0, 20.0));
        let mut rng = swarm::rng::Stream::new(7, "world", "range-test");
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for _ in 0..n {
            x.push(0.3 + 29.4 * rng.uniform());
            y.push(0.3 + 19.4 * rng.uniform());
        }
        let radius = vec![0.2286; n];
        let mut grid = Grid::new(min, max, 0.6, n);
        grid.build(&x, &y, &radius, &vec![true; n]);
        let (mut all, mut near) = (Vec::new(), Vec::new());
        let mut bodies = Vec::new();
        let mut seen = 0;
        for i in 0..n {
            let me = Point2::new(x[i], y[i]);
            let others: Vec<_> = (0..n)
                .filter(|&j| j != i)
                .map(|j| (Point2::new(x[j], y[j]), radius[j]))
                .collect();
            ring.cast(me, 0.3 * i as f64, 0.2286, &others, (min, max), &mut all);
            bodies.clear();
            grid.for_each_within(me.x, me.y, ring.reach(0.2286, 0.2286), |slot| {
                if grid.order[slot] as usize != i {
                    bodies.push((Point2::new(grid.x[slot], grid.y[slot]), grid.radius[slot]));
                }
            });
            assert!(bodies.len() < n - 1, "the query is not all pairs");
            ring.cast(me, 0.3 * i as f64, 0.2286, &bodies, (min, max), &mut near);
            assert_eq!(all, near, "robot {i}");
            seen += all.iter().flatten().count();
        }
        assert!(seen > 1000, "the beams met something: {seen}");
    }
}
