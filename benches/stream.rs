//! Frame-stream throughput on Vulkan: one `detect` after another against
//! `Detector::pipelined(depth)` (frames in flight), same frames, same run.
//! The shared Kinect frames (see benches/common) are streamed in turn;
//! `OBSDET_BENCH_BACKEND` picks the vk backend (default vk-fast).
mod common;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use obsdet::{Backend, Detector};
use std::time::{Duration, Instant};

fn bench(c: &mut Criterion) {
    let frames = common::frames();
    let backend: Backend = std::env::var("OBSDET_BENCH_BACKEND").map_or(Backend::VkFast, |b| b.parse().unwrap());
    let Some(first) = frames.first() else { return };
    let mut detector = match Detector::new(backend, first.params) {
        Ok(d) => d,
        Err(e) => {
            println!("skipping the stream bench: {e}");
            return;
        }
    };
    let names: Vec<&str> = frames.iter().map(|f| f.name).collect();
    println!("streaming {} on {backend}", names.join(", "));
    let mut group = c.benchmark_group(format!("stream/{backend}"));
    group.sample_size(10).warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_secs(1));
    group.throughput(Throughput::Elements(frames.len() as u64));
    let mut rates = vec![];
    for depth in [0usize, 2, 3] {
        let name = if depth == 0 { "one-by-one".to_string() } else { format!("pipelined-{depth}") };
        let mut seconds = vec![];
        group.bench_function(&name, |b| {
            b.iter(|| {
                let start = Instant::now();
                if depth == 0 {
                    for f in &frames {
                        detector.detect(&f.cloud).unwrap();
                    }
                } else {
                    let mut stream = detector.pipelined(depth).unwrap();
                    for f in &frames {
                        stream.push(&f.cloud).unwrap();
                    }
                    stream.finish().unwrap();
                }
                seconds.push(start.elapsed().as_secs_f64());
            })
        });
        let fps = frames.len() as f64 * seconds.len() as f64 / seconds.iter().sum::<f64>();
        println!("{backend} {name}: {fps:.3} frames/s");
        rates.push(fps);
    }
    println!(
        "{backend}: pipelined-2 {:.3}×, pipelined-3 {:.3}× the one-by-one throughput",
        rates[1] / rates[0],
        rates[2] / rates[0]
    );
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
