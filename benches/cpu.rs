//! CPU backends on the shared Kinect frames, in points/ms (Eq. 7), and
//! the full definition's (cpu-full) in both frames beside them, also on
//! the KITTI stereo frame. Criterion's throughput is elements/s = 1000 ×
//! points/ms; the bench also prints points/ms and ms per frame per
//! backend and frame, and the ratios to cpu-single and cpu-multi (issue
//! 15's targets: cpu ≥ 50× cpu-single and 25× cpu-multi, cpu-full ≥ 40×
//! cpu-multi and ≤ 10 ms a Kinect frame, ≤ 5 ms on KITTI).
//! Frame selection: see benches/common (OBSDET_BENCH_FRAMES, OBSDET_BENCH_HALF).
mod common;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, Throughput};
use obsdet::{Backend, Detector, Level};
use std::time::Duration;

/// The backend's detections of `frame` in `level`: points/ms and mean ms.
fn run(
    group: &mut BenchmarkGroup<criterion::measurement::WallTime>,
    frame: &common::Frame,
    backend: Backend,
    level: Level,
) -> (f64, f64) {
    let mut detector = Detector::new(backend, frame.params).unwrap();
    detector.set_level(level).unwrap();
    // The first detection grows the buffers (once a stream): not timed.
    let np = detector.detect(&frame.cloud).unwrap().np;
    group.throughput(Throughput::Elements(np));
    let frame_name = if level == Level::Camera { "camera" } else { "level" };
    let mut ms = vec![];
    group.bench_with_input(BenchmarkId::new(backend.to_string(), frame_name), &frame.cloud, |b, cloud| {
        b.iter(|| ms.push(detector.detect(cloud).unwrap().ms))
    });
    let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
    println!("{} {backend} ({frame_name}): {:.3e} points/ms ({mean:.2} ms per frame)", frame.name, np as f64 / mean);
    (np as f64 / mean, mean)
}

fn bench(c: &mut Criterion) {
    for frame in common::frames() {
        let mut group = c.benchmark_group(format!("kinect/{}", frame.name));
        group.sample_size(10).warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_secs(1));
        let mut rate = |b, l| run(&mut group, &frame, b, l).0;
        let single = rate(Backend::CpuSingle, Level::Camera);
        let multi = rate(Backend::CpuMulti, Level::Camera);
        let cpu = rate(Backend::Cpu, Level::Camera);
        let cpu_level = rate(Backend::Cpu, Level::Auto);
        let full = rate(Backend::CpuFull, Level::Camera);
        let full_level = rate(Backend::CpuFull, Level::Auto);
        println!(
            "{}: cpu-multi / cpu-single = {:.2}×, cpu / cpu-single = {:.1}× (level {:.1}×), \
             cpu / cpu-multi = {:.1}× (level {:.1}×), cpu-full / cpu-multi = {:.1}× (level {:.1}×)",
            frame.name,
            multi / single,
            cpu / single,
            cpu_level / single,
            cpu / multi,
            cpu_level / multi,
            full / multi,
            full_level / multi,
        );
        group.finish();
    }
    if let Some(frame) = common::kitti() {
        let mut group = c.benchmark_group("stereo/kitti");
        group.sample_size(10).warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_secs(1));
        for backend in [Backend::Cpu, Backend::CpuFull] {
            for level in [Level::Camera, Level::Auto] {
                run(&mut group, &frame, backend, level);
            }
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
