//! CPU backends on the shared Kinect frames, in points/ms (Eq. 7).
//! Criterion's throughput is elements/s = 1000 × points/ms; the bench also
//! prints points/ms per backend and the ratios to cpu-single and cpu-multi.
//! Frame selection: see benches/common (OBSDET_BENCH_FRAMES, OBSDET_BENCH_HALF).
mod common;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use obsdet::{Backend, Detector};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    for frame in common::frames() {
        let mut group = c.benchmark_group(format!("kinect/{}", frame.name));
        group.sample_size(10).warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_secs(1));
        let mut rates = vec![];
        for backend in [Backend::CpuSingle, Backend::CpuMulti, Backend::Cpu] {
            let mut detector = Detector::new(backend, frame.params).unwrap();
            let np = detector.detect(&frame.cloud).unwrap().np;
            group.throughput(Throughput::Elements(np));
            let mut ms = vec![];
            group.bench_with_input(BenchmarkId::from_parameter(backend), &frame.cloud, |b, cloud| {
                b.iter(|| ms.push(detector.detect(cloud).unwrap().ms))
            });
            let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
            println!("{} {backend}: {:.3e} points/ms ({mean:.1} ms per frame)", frame.name, np as f64 / mean);
            rates.push(np as f64 / mean);
        }
        println!(
            "{}: cpu-multi / cpu-single = {:.2}×, cpu / cpu-single = {:.1}×, cpu / cpu-multi = {:.1}×",
            frame.name,
            rates[1] / rates[0],
            rates[2] / rates[0],
            rates[2] / rates[1]
        );
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
