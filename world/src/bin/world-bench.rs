//! Times one physics substep of a dense crowd of Creates.
//!
//! `cargo run --release -p world --bin world-bench -- [N ...] [--steps K] [--shuffle]`
//!
//! For each N (default 1000 and 10000): Creates on a hexagonal grid at 0.35 m
//! spacing jittered by +-4 mm (bodies 0.34 m wide: 2 to 16 mm apart), each
//! aimed at the field's centre and driving at full speed, with the lab's
//! noise, slip and radio. After a 0.5 s warm-up that packs the crowd into a
//! jam, K substeps (default 1000) are timed one by one, by the wall clock
//! and by the thread's own CPU time (which time spent descheduled on a busy
//! machine does not inflate). `--shuffle` lists the same crowd in a random
//! order. Set `WORLD_BENCH_VERBOSE=1` to see each warm-up substep.

use nalgebra::{Point2, Vector2};
use std::time::Instant;
use swarm::geometry::Region;
use swarm::rng::Stream;
use swarm::topology::{Field, RadioParams, RobotKind, RobotParams, RobotSpec};
use world::{Command, World};

const HZ: f64 = 500.0;
/// Centre spacing of the start grid: 1 cm gaps, closed by the drive inward.
const SPACING_M: f64 = 0.35;

fn params() -> RobotParams {
    RobotParams {
        steer: Default::default(),
        kind: RobotKind::Create,
        body_radius_m: 0.17,
        wheel_base_m: 0.235,
        max_wheel_speed_m_s: 0.5,
        max_wheel_accel_m_s2: 1.0,
        command_period_s: 0.015,
        counts_per_rev: 508.8,
        wheel_diameter_m: 0.072,
        encoder_noise: 0.02,
        wheel_slip: 0.03,
        bump_ignore_s: 0.0,
        radio: RadioParams {
            delay_s: 0.03,
            jitter_s: 0.01,
            loss: 0.0,
        },
    }
}

fn crowd(n: usize) -> (Field, Vec<RobotSpec>) {
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let row_m = SPACING_M * 3f64.sqrt() / 2.0;
    let margin = 0.5;
    let field = Field {
        min: Point2::new(0.0, 0.0),
        max: Point2::new(
            2.0 * margin + SPACING_M * (cols as f64 + 0.5),
            2.0 * margin + row_m * rows as f64,
        ),
    };
    let centre = Point2::new(field.max.x / 2.0, field.max.y / 2.0);
    let mut rng = Stream::new(1, "bench", "crowd");
    let robots = (0..n)
        .map(|k| {
            let (c, r) = (k % cols, k / cols);
            let shift = if r % 2 == 1 { 0.5 * SPACING_M } else { 0.0 };
            let x = margin + 0.17 + shift + SPACING_M * c as f64 + 0.008 * (rng.uniform() - 0.5);
            let y = margin + 0.17 + row_m * r as f64 + 0.008 * (rng.uniform() - 0.5);
            RobotSpec {
                id: k as u32,
                start: Point2::new(x, y),
                start_heading_rad: (centre.y - y).atan2(centre.x - x),
                region: Region::Circle {
                    center: centre,
                    radius: 1.0,
                },
                offset: Vector2::zeros(),
                params: params(),
            }
        })
        .collect();
    (field, robots)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k]
}

fn bench(n: usize, steps: usize, shuffle: bool) {
    let (field, mut robots) = crowd(n);
    if shuffle {
        // The same crowd listed in a random order: neighbours are no longer
        // neighbours in memory.
        let mut rng = Stream::new(2, "bench", "shuffle");
        for i in (1..robots.len()).rev() {
            let j = (rng.uniform() * (i + 1) as f64) as usize;
            robots.swap(i, j);
        }
    }
    let mut world = World::new(1, &field, &robots, HZ);
    for i in 0..n {
        world.command(
            i,
            Command::Wheels {
                left_m_s: 0.5,
                right_m_s: 0.5,
            },
        );
    }
    let verbose = std::env::var_os("WORLD_BENCH_VERBOSE").is_some();
    for k in 0..250 {
        // commands arrive, wheels spin up, the crowd jams
        world.advance(1.0 / HZ);
        if verbose {
            eprintln!("warm-up {k}: {:?}", world.last_step());
        }
    }
    let mut times_us = Vec::with_capacity(steps);
    let mut cpu_us = Vec::with_capacity(steps);
    let mut rebuilt_cpu = Vec::with_capacity(steps);
    let (mut contact_pairs, mut touching, mut walls, mut passes, mut began) = (0, 0, 0, 0u64, 0);
    let (mut visits, mut checks) = (0, 0);
    let mut max_passes = 0;
    for _ in 0..steps {
        let (t0, c0) = (Instant::now(), world::cpu::thread_cpu_s());
        world.advance(1.0 / HZ);
        cpu_us.push((world::cpu::thread_cpu_s() - c0) * 1e6);
        times_us.push(t0.elapsed().as_secs_f64() * 1e6);
        let s = world.last_step();
        rebuilt_cpu.push((s.rebuilt, *cpu_us.last().unwrap_or(&0.0)));
        if verbose && s.overlap_m > 1e-3 {
            eprintln!("overlap: {s:?}");
        }
        contact_pairs += s.contact_pairs;
        touching += s.touching_pairs;
        walls += s.wall_touches;
        passes += u64::from(s.solver_passes);
        visits += s.solver_visits;
        checks += s.solver_checks;
        max_passes = max_passes.max(s.solver_passes);
        began += s.began;
    }
    let mean_us = times_us.iter().sum::<f64>() / steps as f64;
    times_us.sort_by(f64::total_cmp);
    cpu_us.sort_by(f64::total_cmp);
    let per = |x: usize| x as f64 / steps as f64;
    let median_of = |rebuilt: bool| {
        let mut v: Vec<f64> = rebuilt_cpu
            .iter()
            .filter(|(r, _)| *r == rebuilt)
            .map(|(_, t)| *t)
            .collect();
        v.sort_by(f64::total_cmp);
        (
            v.len(),
            if v.is_empty() {
                f64::NAN
            } else {
                percentile(&v, 0.5)
            },
        )
    };
    let ((n_rebuilt, rebuilt_us), (_, kept_us)) = (median_of(true), median_of(false));
    use std::io::Write;
    let _ = writeln!(
        std::io::stdout(),
        "{n:>6} creates: substep wall median {:7.1} us p99 {:7.1} us mean {:7.1} us | \
         cpu median {:7.1} us p99 {:7.1} us\n               cpu median {:7.1} us with the \
         contact list kept, {:7.1} us in the {n_rebuilt} substeps that rebuilt it\n               per step: \
         {:.0} contact pairs, {:.0} touching pairs, {:.0} wall touches, {:.2} touches begun, \
         solver passes {:.1} (max {max_passes}), {:.0} contact visits, {:.0} checks | max overlap {:.3} mm",
        percentile(&times_us, 0.5),
        percentile(&times_us, 0.99),
        mean_us,
        percentile(&cpu_us, 0.5),
        percentile(&cpu_us, 0.99),
        kept_us,
        rebuilt_us,
        per(contact_pairs),
        per(touching),
        per(walls),
        began as f64 / steps as f64,
        passes as f64 / steps as f64,
        per(visits),
        per(checks),
        world.max_overlap_m() * 1e3,
    );
}

fn main() {
    let mut counts = Vec::new();
    let mut steps = 1000;
    let mut shuffle = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--shuffle" {
            shuffle = true;
        } else if a == "--steps" {
            steps = args.next().and_then(|s| s.parse().ok()).unwrap_or(steps);
        } else if let Ok(n) = a.parse::<usize>() {
            counts.push(n);
        } else {
            eprintln!("usage: world-bench [N ...] [--steps K] [--shuffle]");
            std::process::exit(2);
        }
    }
    if counts.is_empty() {
        counts = vec![1000, 10_000];
    }
    for n in counts {
        bench(n.max(1), steps.max(1), shuffle);
    }
}
