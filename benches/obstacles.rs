//! Objects, laser scan and occupancy grid together, per shared Kinect
//! frame in the level frame (cpu-full's mask, the floor estimate's
//! orientation), against the detection itself. The extractor keeps its
//! buffers between iterations, as in a stream.
mod common;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use obsdet::obstacles::{Extractor, GridOptions, ObjectOptions, Options, ScanOptions, Scene};
use obsdet::{Backend, Detector, Level};
use std::time::{Duration, Instant};

fn bench(c: &mut Criterion) {
    let options = Options {
        objects: Some(ObjectOptions::default()),
        scan: Some(ScanOptions::default()),
        grid: Some(GridOptions::default()),
    };
    for frame in common::frames() {
        let mut group = c.benchmark_group(format!("obstacles/{}", frame.name));
        group.sample_size(20).warm_up_time(Duration::from_millis(100)).measurement_time(Duration::from_secs(2));
        let mut detector = Detector::new(Backend::CpuFull, frame.params).unwrap();
        let d = detector.detect_with(&frame.cloud, Level::Auto).unwrap();
        let scene = Scene::new(&frame.cloud, &d, frame.params.ht, None)
            .unwrap()
            .with_level_cloud(detector.level_cloud())
            .unwrap();
        let mut x = Extractor::new();
        let mut ms = vec![];
        group.bench_with_input(BenchmarkId::from_parameter("objects+scan+grid"), &scene, |b, scene| {
            b.iter(|| {
                let t = Instant::now();
                let found = x.extract(scene, &options).unwrap();
                ms.push(t.elapsed().as_secs_f64() * 1e3);
                found
            })
        });
        let found = x.extract(&scene, &options).unwrap();
        let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
        // Each output alone (the shared rotation of the points included).
        let alone = |o: Options, x: &mut Extractor| {
            let t = Instant::now();
            for _ in 0..20 {
                x.extract(&scene, &o).unwrap();
            }
            t.elapsed().as_secs_f64() * 1e3 / 20.0
        };
        let parts = [
            ("points (none: the detector's level-frame cloud)", alone(Options::default(), &mut x)),
            ("objects", alone(Options { objects: options.objects, ..Options::default() }, &mut x)),
            ("scan", alone(Options { scan: options.scan, ..Options::default() }, &mut x)),
            ("grid", alone(Options { grid: options.grid, ..Options::default() }, &mut x)),
        ];
        let parts: Vec<String> = parts.iter().map(|(n, ms)| format!("{n} {ms:.2}")).collect();
        println!("{}: alone, ms: {}", frame.name, parts.join(", "));
        println!(
            "{}: {} objects, {} scan bins, {}×{} grid in {mean:.2} ms ({:.1} % of cpu-full's {:.1} ms, level frame)",
            frame.name,
            found.objects.as_ref().map_or(0, Vec::len),
            found.scan.as_ref().map_or(0, |s| s.ranges.len()),
            found.grid.as_ref().map_or(0, |g| g.width),
            found.grid.as_ref().map_or(0, |g| g.height),
            100.0 * mean / d.ms,
            d.ms
        );
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
