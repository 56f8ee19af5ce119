//! Times seed 000's sensing in the world's step: the same swarm of Nomad 200s
//! stepped without sensing, with the range rings, and with perfect sensing.
//!
//! `cargo run --release -p world --bin ring-bench -- [N ...] [--steps K]`
//!
//! For each N (default 6, 100 and 1000): Nomads at random in a square at the
//! density of `topologies/line-modified.toml`'s start (six in a 10 ft square),
//! inside a field twice as wide, each driving at a random speed and steering
//! rate, drawn again every second. One step is one control period (50 ms, 25
//! substeps at 500 Hz) and what the world process publishes with it: nothing
//! more without sensing, every robot's 32 beams with the rings, every robot's
//! sightings with perfect sensing. The three worlds are stepped in turn, so that
//! a busy machine slows all three alike, for K steps (default 200) after a
//! 1 s warm-up; each step is timed by the thread's CPU clock. The ratio is the
//! step with sensing over the step without. The first cast of a step also
//! builds the sensing grid: its excess over the other casts is that build.

use nalgebra::{Point2, Vector2};
use swarm::geometry::Region;
use swarm::rng::Stream;
use swarm::topology::{Field, RobotParams, RobotSpec, Sensing, SensingKind};
use world::{Command, World};

const HZ: f64 = 500.0;
const PERIOD_S: f64 = 0.05;
/// line-modified's start: six robots in a 120 in square.
const DENSITY_PER_M2: f64 = 6.0 / (3.048 * 3.048);

fn swarm_of(n: usize) -> (Field, Vec<RobotSpec>) {
    let side = (n as f64 / DENSITY_PER_M2).sqrt();
    let field = Field {
        min: Point2::new(0.0, 0.0),
        max: Point2::new(2.0 * side, 2.0 * side),
    };
    let mut rng = Stream::new(1, "bench", "nomads");
    let params = RobotParams::nomad200();
    let clearance = 2.0 * params.body_radius_m + 0.05;
    let mut at: Vec<Point2<f64>> = Vec::with_capacity(n);
    while at.len() < n {
        let p = Point2::new(
            0.5 * side + side * rng.uniform(),
            0.5 * side + side * rng.uniform(),
        );
        // (Quadratic, but only at set-up.)
        if at.iter().all(|q| (q - p).norm() >= clearance) {
            at.push(p);
        }
    }
    let robots = at
        .iter()
        .enumerate()
        .map(|(k, &start)| RobotSpec {
            id: k as u32 + 1,
            start,
            start_heading_rad: std::f64::consts::TAU * rng.uniform(),
            region: Region::Circle {
                center: start,
                radius: 1.0,
            },
            offset: Vector2::zeros(),
            params: params.clone(),
        })
        .collect();
    (field, robots)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One world of the comparison and its timings.
struct Run {
    world: World,
    step_us: Vec<f64>,
    first_cast_us: Vec<f64>,
    other_casts_us: Vec<f64>,
    readings: u64,
}

impl Run {
    fn new(field: &Field, robots: &[RobotSpec], sensing: Option<Sensing>) -> Run {
        let mut world = World::new(1, field, robots, HZ);
        world.set_sensing(sensing);
        Run {
            world,
            step_us: Vec::new(),
            first_cast_us: Vec::new(),
            other_casts_us: Vec::new(),
            readings: 0,
        }
    }

    /// One control period and its sensing; timed unless warming up.
    fn step(&mut self, commands: &[Command], timed: bool, ranges: &mut Vec<f32>) {
        let mut sightings = Vec::new();
        let t0 = world::cpu::thread_cpu_s();
        for (i, c) in commands.iter().enumerate() {
            self.world.command(i, *c);
        }
        self.world.advance(PERIOD_S);
        let kind = self.world.sensing().map(|s| s.kind);
        let mut casts = 0.0;
        for i in 0..self.world.len() {
            let c0 = world::cpu::thread_cpu_s();
            let got = match kind {
                Some(SensingKind::Ring) => self.world.range(i, ranges).map(|_| ranges.len()),
                Some(SensingKind::Perfect) => self
                    .world
                    .sighted(i, &mut sightings)
                    .map(|_| sightings.len()),
                None => None,
            };
            let dt = (world::cpu::thread_cpu_s() - c0) * 1e6;
            if timed && got.is_some() {
                if i == 0 {
                    self.first_cast_us.push(dt);
                } else {
                    casts += dt;
                }
                self.readings += got.unwrap_or(0) as u64;
            }
        }
        if timed {
            self.step_us.push((world::cpu::thread_cpu_s() - t0) * 1e6);
            if self.world.len() > 1 && kind.is_some() {
                self.other_casts_us
                    .push(casts / (self.world.len() - 1) as f64);
            }
        }
    }
}

fn bench(n: usize, steps: usize) {
    let (field, robots) = swarm_of(n);
    let rings = Sensing::nomad200();
    let perfect = Sensing {
        kind: SensingKind::Perfect,
        ..rings
    };
    let mut runs = [
        Run::new(&field, &robots, None),
        Run::new(&field, &robots, Some(rings)),
        Run::new(&field, &robots, Some(perfect)),
    ];
    let mut rng = Stream::new(2, "bench", "commands");
    let p = RobotParams::nomad200();
    let mut commands = vec![Command::Stop; n];
    let mut ranges = Vec::new();
    let warm_up = (1.0 / PERIOD_S) as usize;
    for k in 0..warm_up + steps {
        let new_commands = k % 20 == 0;
        if new_commands {
            for c in commands.iter_mut() {
                *c = Command::Synchro {
                    speed_m_s: p.max_wheel_speed_m_s * (2.0 * rng.uniform() - 1.0),
                    steer_rad_s: p.steer.max_rate_rad_s * (2.0 * rng.uniform() - 1.0),
                };
            }
        }
        // Commands only when new: the same for all three worlds.
        let given: &[Command] = if new_commands { &commands } else { &[] };
        for r in runs.iter_mut() {
            r.step(given, k >= warm_up, &mut ranges);
        }
    }
    let plain = median(&mut runs[0].step_us);
    let mut line = format!("{n:>5} nomads: step {plain:9.1} us without sensing");
    let [_, with_rings, with_perfect] = &mut runs;
    for (name, r) in [("rings", with_rings), ("perfect", with_perfect)] {
        let step = median(&mut r.step_us);
        let first = median(&mut r.first_cast_us);
        let other = if r.other_casts_us.is_empty() {
            f64::NAN
        } else {
            median(&mut r.other_casts_us)
        };
        line += &format!(
            " | {name} {step:9.1} us (x{:.2}), a cast {other:6.2} us, the grid ~{:6.2} us, {:.0} readings/step",
            step / plain,
            (first - other).max(0.0),
            r.readings as f64 / steps as f64,
        );
    }
    use std::io::Write;
    let _ = writeln!(std::io::stdout(), "{line}");
}

fn main() {
    let mut counts = Vec::new();
    let mut steps = 200;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--steps" {
            steps = args.next().and_then(|s| s.parse().ok()).unwrap_or(steps);
        } else if let Ok(n) = a.parse::<usize>() {
            counts.push(n);
        } else {
            eprintln!("usage: ring-bench [N ...] [--steps K]");
            std::process::exit(2);
        }
    }
    if counts.is_empty() {
        counts = vec![6, 100, 1000];
    }
    for n in counts {
        bench(n.max(1), steps.max(1));
    }
}
