//! The cost of measuring: what a receive pays for its delay to be recorded, and what
//! the statistics thread pays per period. `cargo bench -p swarm --bench latency`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use swarm::latency::{snapshot, Kind, Probe};
use swarm::msg::Header;

fn header(count: u32) -> Header {
    Header {
        seq: u64::from(count),
        sim_time_ns: 0,
        publish_mono_ns: swarm::time::monotonic_ns(),
        sender: 1,
        count,
    }
}

fn costs(c: &mut Criterion) {
    // What the receive path pays: the clock read, the lock, one histogram count.
    let probe = Probe::new("bench/hop", Kind::Woken);
    let mut count = 0u32;
    let h = header(0);
    c.bench_function("probe.received (clock + lock + record)", |b| {
        b.iter(|| {
            count = count.wrapping_add(1);
            probe.received(black_box(&Header { count, ..h }));
        })
    });
    c.bench_function("monotonic_ns alone", |b| {
        b.iter(|| black_box(swarm::time::monotonic_ns()))
    });
    // What the statistics thread pays each period for a process with 40 pairs
    // (an agent of a 32-robot complete graph), off the measured path.
    let probes: Vec<Probe> = (0..40)
        .map(|i| Probe::new(&format!("bench/pair-{i}"), Kind::Woken))
        .collect();
    c.bench_function("snapshot of 40 pairs with 1000 delays each", |b| {
        b.iter(|| {
            for p in &probes {
                let base = swarm::time::monotonic_ns();
                for k in 0..1000u32 {
                    p.received_at(
                        &Header {
                            count: k + 1,
                            publish_mono_ns: base,
                            ..h
                        },
                        base + 20_000 + u64::from(k) * 37,
                    );
                }
            }
            black_box(serde_json::to_vec(&snapshot()).unwrap().len())
        })
    });
}

criterion_group!(benches, costs);
criterion_main!(benches);
