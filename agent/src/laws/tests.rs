use super::*;
use std::f64::consts::PI;

fn algorithm(law: Law, alpha: f64, beta: f64) -> Algorithm {
    Algorithm {
        law,
        alpha_m_s: alpha,
        beta_per_s: beta,
        lookahead_m: 0.1,
        vision_radius_m: 0.5,
        safe_distance_m: 0.25,
        boundary_layer_m: None,
        // As the thesis prints law (3.1); the tests of the other reading set it.
        zone_offset: ZoneOffset::AsPrinted,
        formation: None,
    }
}

fn peer(id: u32, x: f64, y: f64) -> Peer {
    Peer {
        id,
        position: Point2::new(x, y),
        offset: Vector2::zeros(),
    }
}

fn circle(x: f64, y: f64, radius: f64) -> Region {
    Region::Circle {
        center: Point2::new(x, y),
        radius,
    }
}

fn inputs<'a>(
    position: Point2<f64>,
    region: &'a Region,
    neighbours: &'a [Peer],
    algorithm: &'a Algorithm,
) -> LawInputs<'a> {
    LawInputs {
        id: 0,
        position,
        offset: Vector2::zeros(),
        region,
        neighbours,
        others: &[],
        algorithm,
    }
}

fn assert_close(a: Vector2<f64>, b: Vector2<f64>, tol: f64) {
    assert!((a - b).norm() <= tol, "{a:?} != {b:?}");
}

// Own position (0, 0); neighbours at (1, 2), (-1, 0), (0, 3): the signum sum is
// x: 1 - 1 + 0 = 0, y: 1 + 0 + 1 = 2. Region: circle at (3, 4) radius 1, so
// P(x) - x = (3, 4) * (1 - 1/5) = (2.4, 3.2).
fn hand_case() -> (Region, Vec<Peer>) {
    (
        circle(3.0, 4.0, 1.0),
        vec![peer(1, 1.0, 2.0), peer(2, -1.0, 0.0), peer(3, 0.0, 3.0)],
    )
}

#[test]
fn principal_matches_hand_computation_and_ignores_beta() {
    let (region, n) = hand_case();
    let a = algorithm(Law::Principal, 0.5, 0.1);
    let u = control(&inputs(Point2::origin(), &region, &n, &a));
    assert_close(u, Vector2::new(2.4, 0.5 * 2.0 + 3.2), 1e-12);
}

#[test]
fn scaled_matches_hand_computation() {
    let (region, n) = hand_case();
    let a = algorithm(Law::Scaled, 0.5, 0.1);
    let u = control(&inputs(Point2::origin(), &region, &n, &a));
    assert_close(u, Vector2::new(0.24, 1.0 + 0.32), 1e-12);
}

#[test]
fn signum_of_zero_is_zero() {
    let region = circle(0.0, 0.0, 1.0);
    let n = [peer(1, 0.0, 0.5), peer(2, 0.3, 0.5)];
    let a = algorithm(Law::Principal, 1.0, 1.0);
    // Inside the region: the projection term is zero; x differences 0 and 0.3.
    let u = control(&inputs(Point2::new(0.0, 0.0), &region, &n, &a));
    assert_close(u, Vector2::new(1.0, 2.0), 0.0);
}

#[test]
fn zone_offset_as_printed_uses_raw_neighbour_positions() {
    let (region, mut n) = hand_case();
    for p in &mut n {
        p.offset = Vector2::new(10.0, 10.0); // must be ignored as printed
    }
    let a = algorithm(Law::ZoneOffset, 0.5, 0.1);
    let mut i = inputs(Point2::origin(), &region, &n, &a);
    i.offset = Vector2::new(0.5, 0.0);
    // x + h = (0.5, 0): x differences 0.5, -1.5, -0.5 -> -1; y as before -> 2.
    let z = Vector2::new(0.5, 0.0);
    let to_centre = Vector2::new(3.0, 4.0) - z;
    let proj = to_centre * (1.0 - 1.0 / to_centre.norm());
    let u = control(&i);
    assert_close(u, Vector2::new(-0.5, 1.0) + 0.1 * proj, 1e-12);
}

#[test]
fn zone_offset_points_reading_offsets_both_ends() {
    let (region, mut n) = hand_case();
    n[1].offset = Vector2::new(2.0, 0.0); // (-1, 0) -> (1, 0)
    let mut a = algorithm(Law::ZoneOffset, 0.5, 0.1);
    a.zone_offset = ZoneOffset::OffsetPoints;
    let mut i = inputs(Point2::origin(), &region, &n, &a);
    i.offset = Vector2::new(0.5, 0.0);
    // x differences from 0.5: 0.5, 0.5, -0.5 -> +1; y -> 2.
    let z = Vector2::new(0.5, 0.0);
    let to_centre = Vector2::new(3.0, 4.0) - z;
    let proj = to_centre * (1.0 - 1.0 / to_centre.norm());
    assert_close(control(&i), Vector2::new(0.5, 1.0) + 0.1 * proj, 1e-12);
}

#[test]
fn the_laws_without_offsets_read_neighbours_as_printed_whatever_the_algorithm_says() {
    let (region, mut n) = hand_case();
    for p in &mut n {
        p.offset = Vector2::new(10.0, -10.0);
    }
    for law in [Law::Principal, Law::Scaled] {
        let printed = algorithm(law, 0.5, 0.1);
        let offset_points = Algorithm {
            zone_offset: ZoneOffset::OffsetPoints,
            ..printed.clone()
        };
        let p = Point2::new(0.3, -0.7);
        assert_eq!(
            control(&inputs(p, &region, &n, &offset_points)),
            control(&inputs(p, &region, &n, &printed)),
            "{law:?}"
        );
    }
}

#[test]
fn zero_offset_zone_law_is_the_scaled_law() {
    let (region, n) = hand_case();
    let z = algorithm(Law::ZoneOffset, 0.5, 0.1);
    let s = algorithm(Law::Scaled, 0.5, 0.1);
    let p = Point2::new(0.3, -0.7);
    assert_eq!(
        control(&inputs(p, &region, &n, &z)),
        control(&inputs(p, &region, &n, &s))
    );
}

#[test]
fn boundary_layer_is_linear_inside_and_saturates_outside() {
    let region = circle(0.0, 0.0, 1.0);
    let n = [peer(1, 0.01, -0.5), peer(2, -0.005, 0.0)];
    let mut a = algorithm(Law::Scaled, 1.0, 0.1);
    a.boundary_layer_m = Some(0.02);
    let u = control(&inputs(Point2::origin(), &region, &n, &a));
    // x: 0.01/0.02 - 0.005/0.02 = 0.25; y: -1 (saturated) + 0.
    assert_close(u, Vector2::new(0.25, -1.0), 1e-12);
    // A zero or negative width means no layer.
    a.boundary_layer_m = Some(0.0);
    let u = control(&inputs(Point2::origin(), &region, &n, &a));
    assert_close(u, Vector2::new(0.0, -1.0), 0.0);
}

#[test]
fn neighbour_gradient_hand_values() {
    let (d, r) = (0.25, 0.5);
    // s = 0.4 > d: (0.4 - 0.25) / (0.4 - 0.5)^2 = 15 along e.
    assert_close(
        neighbour_gradient(&Vector2::new(0.4, 0.0), d, r),
        Vector2::new(15.0, 0.0),
        1e-9,
    );
    // s = 0.1 <= d: 20 (0.1 - 0.25)/0.1 = -30 along e (a diagonal e this time).
    let e = Vector2::new(0.06, 0.08);
    assert_close(neighbour_gradient(&e, d, r), e / 0.1 * -30.0, 1e-9);
    // At s = d exactly: zero (both branches vanish there).
    assert_close(
        neighbour_gradient(&Vector2::new(0.0, 0.25), d, r),
        Vector2::zeros(),
        1e-12,
    );
}

#[test]
fn neighbour_gradient_pole_is_clamped_and_monotone() {
    let (d, r) = (0.25, 0.5);
    let eps: f64 = NEIGHBOUR_CLAMP_FRACTION * (r - d);
    let at = |s: f64| neighbour_gradient(&Vector2::new(s, 0.0), d, r).x;
    let at_pole = at(r);
    assert!(at_pole.is_finite());
    assert!((at_pole - (r - d) / (eps * eps)).abs() < 1e-9);
    // Growing all the way: into the clamp, through the pole and beyond it.
    let mut last = 0.0;
    for k in 0..=400 {
        let s = d + 1e-6 + k as f64 * 0.001;
        let g = at(s);
        assert!(g.is_finite() && g > last, "not growing at s = {s}");
        last = g;
    }
}

#[test]
fn non_neighbour_gradient_hand_values() {
    let (d, r) = (0.25, 0.5);
    let g = |s: f64| non_neighbour_gradient(&Vector2::new(0.0, s), d, r).y;
    assert_eq!(g(0.51), 0.0);
    assert_eq!(g(2.0), 0.0);
    // Mid band: pi/(R - d) * sin(pi/2) = 4 pi.
    assert!((g(0.375) - 4.0 * PI).abs() < 1e-9);
    // Band edges: zero (continuous with the repulsion at d, and with 0 beyond R).
    assert!(g(0.25).abs() < 1e-12);
    assert!(g(0.5).abs() < 1e-9);
    // Inside d: the repulsion 20 (s - d)/s.
    assert!((g(0.2) - 20.0 * (0.2 - 0.25) / 0.2).abs() < 1e-9);
}

#[test]
fn non_neighbour_band_is_the_printed_term_in_the_figure_units() {
    // d = 2, R = 2.5 (figure 3.3): the scaled band term equals 2 pi e sin(2 pi (s - d))/s.
    for k in 1..50 {
        let s = 2.0 + k as f64 * 0.01;
        let e = Vector2::new(s * 0.6, s * 0.8);
        let printed = 2.0 * PI * e * (2.0 * PI * (s - 2.0)).sin() / s;
        assert_close(non_neighbour_gradient(&e, 2.0, 2.5), printed, 1e-9);
    }
}

fn avoidance_inputs<'a>(
    id: u32,
    position: Point2<f64>,
    region: &'a Region,
    neighbours: &'a [Peer],
    others: &'a [Peer],
    algorithm: &'a Algorithm,
) -> LawInputs<'a> {
    LawInputs {
        id,
        others,
        ..inputs(position, region, neighbours, algorithm)
    }
}

#[test]
fn avoidance_matches_hand_computation() {
    let region = circle(1.0, 0.0, 0.5); // P(0,0) - (0,0) = (0.5, 0)
    let a = algorithm(Law::Avoidance, 0.3, 0.1);
    // Neighbour at (-0.4, 0): e = (0.4, 0), gradient (15, 0).
    // Non-neighbour at (0, 0.1): e = (0, -0.1), gradient (0, -0.1)/0.1 * -30 = (0, 30).
    // A non-neighbour out of sight at (0, -0.6) contributes nothing.
    let n = [peer(1, -0.4, 0.0)];
    let o = [peer(2, 0.0, 0.1), peer(3, 0.0, -0.6)];
    let u = control(&avoidance_inputs(0, Point2::origin(), &region, &n, &o, &a));
    assert_close(u, Vector2::new(-0.3 + 0.05, -0.3), 1e-12);
}

#[test]
fn avoidance_repels_inside_safe_distance_and_attracts_neighbours_outside() {
    let region = circle(0.0, 0.0, 10.0); // no projection term
    let a = algorithm(Law::Avoidance, 1.0, 0.1);
    let close = [peer(1, 0.1, 0.1)];
    let far = [peer(1, 0.4, 0.4)];
    let u = control(&avoidance_inputs(
        0,
        Point2::origin(),
        &region,
        &close,
        &[],
        &a,
    ));
    assert_close(u, Vector2::new(-1.0, -1.0), 0.0);
    let u = control(&avoidance_inputs(
        0,
        Point2::origin(),
        &region,
        &far,
        &[],
        &a,
    ));
    assert_close(u, Vector2::new(1.0, 1.0), 0.0);
    // The same robot as a non-neighbour beyond R is ignored.
    let u = control(&avoidance_inputs(
        0,
        Point2::origin(),
        &region,
        &[],
        &far,
        &a,
    ));
    assert_close(u, Vector2::zeros(), 0.0);
}

#[test]
fn coincident_robots_push_apart_deterministically() {
    let region = circle(0.0, 0.0, 10.0);
    let a = algorithm(Law::Avoidance, 1.0, 0.1);
    let p = Point2::new(0.2, 0.2);
    let u_low = control(&avoidance_inputs(
        3,
        p,
        &region,
        &[],
        &[peer(7, 0.2, 0.2)],
        &a,
    ));
    let u_high = control(&avoidance_inputs(
        7,
        p,
        &region,
        &[peer(3, 0.2, 0.2)],
        &[],
        &a,
    ));
    assert_close(u_low, Vector2::new(1.0, 0.0), 0.0);
    assert_close(u_high, Vector2::new(-1.0, 0.0), 0.0);
}

#[test]
fn bad_input_is_ignored_or_stops_the_robot() {
    let region = circle(3.0, 4.0, 1.0);
    let a = algorithm(Law::Scaled, 0.5, 0.1);
    let n = [peer(1, f64::NAN, 0.0), peer(2, 1.0, 1.0)];
    let u = control(&inputs(Point2::origin(), &region, &n, &a));
    assert_close(u, Vector2::new(0.5 + 0.24, 0.5 + 0.32), 1e-12);
    let u = control(&inputs(Point2::new(f64::INFINITY, 0.0), &region, &n, &a));
    assert_eq!(u, Vector2::zeros());
    let a = algorithm(Law::Avoidance, 0.5, 0.1);
    let u = control(&inputs(Point2::new(f64::NAN, 0.0), &region, &n, &a));
    assert_eq!(u, Vector2::zeros());
}

// --- A tiny simulation: single integrators, Euler steps, exact positions. ---

const DT: f64 = 1e-3;

struct Team {
    regions: Vec<Region>,
    offsets: Vec<Vector2<f64>>,
    x: Vec<Point2<f64>>,
    /// `neighbours[i]`: the indices robot i hears.
    neighbours: Vec<Vec<usize>>,
}

impl Team {
    fn ring(regions: Vec<Region>, start: Vec<Point2<f64>>) -> Self {
        let n = regions.len();
        Team {
            offsets: vec![Vector2::zeros(); n],
            neighbours: (0..n).map(|i| vec![(i + n - 1) % n, (i + 1) % n]).collect(),
            regions,
            x: start,
        }
    }

    fn peer(&self, j: usize) -> Peer {
        Peer {
            id: j as u32,
            position: self.x[j],
            offset: self.offsets[j],
        }
    }

    /// One synchronous Euler step; returns the commands.
    fn step(&mut self, a: &Algorithm) -> Vec<Vector2<f64>> {
        let n = self.x.len();
        let u: Vec<Vector2<f64>> = (0..n)
            .map(|i| {
                let neighbours: Vec<Peer> =
                    self.neighbours[i].iter().map(|&j| self.peer(j)).collect();
                let others: Vec<Peer> = (0..n)
                    .filter(|&j| j != i && !self.neighbours[i].contains(&j))
                    .map(|j| self.peer(j))
                    .collect();
                control(&LawInputs {
                    id: i as u32,
                    position: self.x[i],
                    offset: self.offsets[i],
                    region: &self.regions[i],
                    neighbours: &neighbours,
                    others: &others,
                    algorithm: a,
                })
            })
            .collect();
        for (x, u) in self.x.iter_mut().zip(&u) {
            *x += u * DT;
        }
        u
    }

    fn mean(&self) -> Point2<f64> {
        let s: Vector2<f64> = self.x.iter().map(|p| p.coords).sum();
        Point2::from(s / self.x.len() as f64)
    }
}

/// A circular region as (centre, radius), for the brute-force optimum.
type Disc = (Point2<f64>, f64);

/// `sum_i dist(x, X_i)^2` for circles, computed here without `Region::project`.
fn cost(circles: &[Disc], x: &Point2<f64>) -> f64 {
    circles
        .iter()
        .map(|(c, r)| ((x - c).norm() - r).max(0.0).powi(2))
        .sum()
}

/// Brute force: a grid search, zoomed in ten times around the best cell.
fn optimum(circles: &[Disc]) -> Point2<f64> {
    let (mut centre, mut half) = (Point2::new(0.0, 0.0), 5.0);
    for _ in 0..8 {
        let mut best = (f64::INFINITY, centre);
        for i in -50..=50 {
            for j in -50..=50 {
                let p = centre + Vector2::new(i as f64, j as f64) * (half / 50.0);
                let c = cost(circles, &p);
                if c < best.0 {
                    best = (c, p);
                }
            }
        }
        centre = best.1;
        half /= 10.0;
    }
    centre
}

fn asymmetric_case(scale: f64) -> (Vec<Disc>, Vec<Point2<f64>>) {
    let circles = vec![
        (Point2::new(0.0, 0.0), 0.3),
        (Point2::new(2.0, 0.2), 0.5),
        (Point2::new(1.5, 1.8), 0.2),
        (Point2::new(-0.3, 1.2), 0.4),
    ];
    let start = vec![
        Point2::new(-0.5, -0.4),
        Point2::new(2.4, 0.0),
        Point2::new(1.2, 2.2),
        Point2::new(-0.8, 1.0),
    ];
    (
        circles
            .into_iter()
            .map(|(c, r)| (Point2::from(c.coords * scale), r * scale))
            .collect(),
        start
            .into_iter()
            .map(|p| Point2::from(p.coords * scale))
            .collect(),
    )
}

fn regions(circles: &[Disc]) -> Vec<Region> {
    circles
        .iter()
        .map(|(c, r)| Region::Circle {
            center: *c,
            radius: *r,
        })
        .collect()
}

fn run_to_optimum(a: &Algorithm, scale: f64, seconds: f64) -> (Team, Point2<f64>) {
    let (circles, start) = asymmetric_case(scale);
    let target = optimum(&circles);
    let mut team = Team::ring(regions(&circles), start);
    for _ in 0..(seconds / DT) as usize {
        team.step(a);
    }
    (team, target)
}

#[test]
fn brute_force_optimum_is_a_minimum() {
    let (circles, _) = asymmetric_case(1.0);
    let x = optimum(&circles);
    // The gradient sum_i (x - P_i(x)) vanishes there.
    let g: Vector2<f64> = circles
        .iter()
        .map(|(c, r)| {
            let v = x - c;
            v * ((v.norm() - r).max(0.0) / v.norm())
        })
        .sum();
    assert!(g.norm() < 1e-5, "{g:?}");
}

#[test]
fn scaled_law_brings_the_team_mean_to_the_optimum() {
    let a = algorithm(Law::Scaled, 0.1, 0.1);
    let (team, target) = run_to_optimum(&a, 1.0, 150.0);
    let err = (team.mean() - target).norm();
    assert!(
        err < 1e-3,
        "mean {:?} optimum {target:?} error {err}",
        team.mean()
    );
    // And the team has met (to within the signum chattering).
    for x in &team.x {
        assert!((x - team.mean()).norm() < 1e-2, "{x:?}");
    }
}

#[test]
fn principal_law_brings_the_team_mean_to_the_optimum() {
    let a = algorithm(Law::Principal, 0.5, 0.0);
    let (team, target) = run_to_optimum(&a, 0.2, 30.0);
    let err = (team.mean() - target).norm();
    assert!(
        err < 1e-3,
        "mean {:?} optimum {target:?} error {err}",
        team.mean()
    );
    for x in &team.x {
        assert!((x - team.mean()).norm() < 1e-2, "{x:?}");
    }
}

#[test]
fn boundary_layer_stops_the_chattering() {
    let mut a = algorithm(Law::Scaled, 0.1, 0.1);
    a.boundary_layer_m = Some(0.01);
    let (circles, start) = asymmetric_case(1.0);
    let target = optimum(&circles);
    let mut team = Team::ring(regions(&circles), start);
    let mut u = Vec::new();
    for _ in 0..(150.0 / DT) as usize {
        u = team.step(&a);
    }
    // Without the layer the robots keep switching at speed ~alpha at the
    // meeting point; with it they come to rest.
    for u in &u {
        assert!(u.norm() < 1e-3 * a.alpha_m_s, "{u:?}");
    }
    // The layer leaves the robots up to a layer width apart, so the mean is
    // near, not at, the optimum.
    assert!((team.mean() - target).norm() < 0.02);
}

#[test]
fn zone_offset_points_hold_the_formation_around_the_optimum() {
    let mut a = algorithm(Law::ZoneOffset, 0.1, 0.1);
    a.zone_offset = ZoneOffset::OffsetPoints;
    let (circles, start) = asymmetric_case(1.0);
    let target = optimum(&circles);
    let mut team = Team::ring(regions(&circles), start);
    // A square formation, offsets summing to zero: robot i sits at -h_i.
    team.offsets = vec![
        Vector2::new(0.2, 0.2),
        Vector2::new(-0.2, 0.2),
        Vector2::new(-0.2, -0.2),
        Vector2::new(0.2, -0.2),
    ];
    for _ in 0..(150.0 / DT) as usize {
        team.step(&a);
    }
    assert!((team.mean() - target).norm() < 1e-3, "{:?}", team.mean());
    for (x, h) in team.x.iter().zip(&team.offsets) {
        assert!((x + h - target).norm() < 1e-2, "{x:?}");
    }
}

/// Two robots whose regions lie behind each other: they must cross.
fn head_on(neighbours: bool, y_offset: f64) -> f64 {
    let mut a = algorithm(Law::Avoidance, 0.3, 0.1);
    a.safe_distance_m = 0.5;
    a.vision_radius_m = 1.0;
    let mut team = Team {
        regions: vec![circle(1.0, 0.0, 0.1), circle(-1.0, 0.0, 0.1)],
        offsets: vec![Vector2::zeros(); 2],
        x: vec![Point2::new(-1.0, 0.0), Point2::new(1.0, y_offset)],
        neighbours: if neighbours {
            vec![vec![1], vec![0]]
        } else {
            vec![vec![], vec![]]
        },
    };
    let mut closest = f64::INFINITY;
    for _ in 0..(60.0 / DT) as usize {
        team.step(&a);
        closest = closest.min((team.x[0] - team.x[1]).norm());
    }
    closest
}

#[test]
fn avoidance_keeps_neighbours_apart_head_on() {
    for y in [0.0, 0.01] {
        let closest = head_on(true, y);
        assert!(closest > 2.0 * 0.17, "closest {closest} (y offset {y})");
    }
}

#[test]
fn avoidance_keeps_non_neighbours_apart_head_on() {
    for y in [0.0, 0.01] {
        let closest = head_on(false, y);
        assert!(closest > 2.0 * 0.17, "closest {closest} (y offset {y})");
    }
}

#[test]
fn without_avoidance_the_head_on_robots_collide() {
    // The control case: the scaled law alone drives them through each other.
    let a = algorithm(Law::Scaled, 0.3, 0.1);
    let mut team = Team {
        regions: vec![circle(1.0, 0.0, 0.1), circle(-1.0, 0.0, 0.1)],
        offsets: vec![Vector2::zeros(); 2],
        x: vec![Point2::new(-1.0, 0.0), Point2::new(1.0, 0.0)],
        neighbours: vec![vec![1], vec![0]],
    };
    let mut closest = f64::INFINITY;
    for _ in 0..(60.0 / DT) as usize {
        team.step(&a);
        closest = closest.min((team.x[0] - team.x[1]).norm());
    }
    assert!(closest < 0.01, "{closest}");
}

// --- When law 3.2 can hold a robot back (README, "When law 3.2 keeps robots apart"). ---

#[test]
fn avoidance_opposes_the_pull_of_the_region_by_at_most_sqrt2_alpha() {
    // A non-neighbour touching the robot (centres 0.34 m apart) stands right in its way
    // to its region, in every direction n. The avoidance term is -alpha sgn(G) whatever
    // the distance, so the command's component along n is exactly
    // beta delta - alpha (|n_x| + |n_y|): the robot is held back where
    // beta delta < alpha (|n_x| + |n_y|) (always within alpha/beta of its region, never
    // beyond sqrt(2) alpha/beta), and pushes into the other robot otherwise.
    let mut a = algorithm(Law::Avoidance, 0.1, 0.1);
    a.safe_distance_m = 0.5;
    a.vision_radius_m = 1.0;
    let rho = 0.1;
    for k in 0..48 {
        let theta = f64::from(k) * PI / 24.0 + 0.01;
        let n = Vector2::new(theta.cos(), theta.sin());
        let opposition = a.alpha_m_s * (n.x.abs() + n.y.abs());
        let other = [Peer {
            id: 1,
            position: Point2::from(n * 0.34),
            offset: Vector2::zeros(),
        }];
        for delta in [0.5, 0.99, 1.01, 1.2, 1.42, 3.0] {
            let region = Region::Circle {
                center: Point2::from(n * (delta + rho)),
                radius: rho,
            };
            let u = control(&avoidance_inputs(
                0,
                Point2::origin(),
                &region,
                &[],
                &other,
                &a,
            ));
            let along = u.dot(&n);
            let expected = a.beta_per_s * delta - opposition;
            assert!(
                (along - expected).abs() < 1e-12,
                "{along} at {theta}, {delta}"
            );
            if delta < a.alpha_m_s / a.beta_per_s {
                assert!(along < 0.0, "not held at {theta}, delta {delta}");
            }
            if delta > 2f64.sqrt() * a.alpha_m_s / a.beta_per_s {
                assert!(along > 0.0, "held at {theta}, delta {delta}");
            }
        }
    }
}

/// Two non-neighbours head-on along a diagonal, starting 2.1 m from the middle, each
/// with its region (radius 0.1 m) centred 1.41 m past the middle on the other's side;
/// returns their closest approach.
fn diagonal_stand_off(alpha: f64) -> f64 {
    let mut a = algorithm(Law::Avoidance, alpha, 0.1);
    a.safe_distance_m = 0.5;
    a.vision_radius_m = 1.0;
    let mut team = Team {
        regions: vec![circle(1.0, 1.0, 0.1), circle(-1.0, -1.0, 0.1)],
        offsets: vec![Vector2::zeros(); 2],
        x: vec![Point2::new(-1.5, -1.5), Point2::new(1.5, 1.5)],
        neighbours: vec![vec![], vec![]],
    };
    let mut closest = f64::INFINITY;
    for _ in 0..(120.0 / DT) as usize {
        team.step(&a);
        closest = closest.min((team.x[0] - team.x[1]).norm());
    }
    closest
}

#[test]
fn avoidance_stops_robots_where_the_pull_of_the_region_is_sqrt2_alpha() {
    // With alpha = 0.1 m/s and beta = 0.1 /s the robots meet 1.56 m from their regions,
    // beyond sqrt(2) alpha/beta = 1.41 m: they creep on and stop where the pull has
    // fallen to sqrt(2) alpha, 1.51 m from each region's centre, that is 0.1 m short
    // of the middle: 0.2 m apart, whatever d_ij. (thesis-avoidance.toml stops so,
    // 0.42 m apart, and touches for alpha below 96 mm/s.)
    let closest = diagonal_stand_off(0.1);
    assert!((closest - 0.2).abs() < 0.005, "{closest}");
    // With alpha = 0.15 m/s they meet within sqrt(2) alpha/beta = 2.1 m of their
    // regions and are held about d_ij apart.
    let closest = diagonal_stand_off(0.15);
    assert!(closest > 0.45, "{closest}");
}
