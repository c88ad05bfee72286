//! Vulkan kernels K1, K2, K3, vk-fast and vk-full on the shared Kinect
//! frames beside cpu-multi, cpu and cpu-full (camera frame),
//! in points/ms (Eq. 7), with the mean per-dispatch GPU times (upload,
//! compute, readback) from timestamps. Skips itself without a device.
//! Frame selection: see benches/common (OBSDET_BENCH_FRAMES, OBSDET_BENCH_HALF).
mod common;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use obsdet::vk::StageTimes;
use obsdet::{Backend, Detector};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    for frame in common::frames() {
        let mut group = c.benchmark_group(format!("vk/{}", frame.name));
        group.sample_size(10).warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_secs(1));
        let (mut multi_rate, mut k3_rate) = (None, None);
        let backends = [
            Backend::CpuMulti,
            Backend::Cpu,
            Backend::CpuFull,
            Backend::VkK1,
            Backend::VkK2,
            Backend::VkK3,
            Backend::VkFast,
            Backend::VkFull,
        ];
        for backend in backends {
            let mut detector = match Detector::new(backend, frame.params) {
                Ok(d) => d,
                Err(e) => {
                    println!("skipping {backend}: {e}");
                    continue;
                }
            };
            let np = detector.detect(&frame.cloud).unwrap().np;
            group.throughput(Throughput::Elements(np));
            let mut runs: Vec<(f64, Option<StageTimes>)> = vec![];
            group.bench_with_input(BenchmarkId::from_parameter(backend), &frame.cloud, |b, cloud| {
                b.iter(|| {
                    let d = detector.detect(cloud).unwrap();
                    runs.push((d.ms, d.stages));
                })
            });
            let n = runs.len().max(1) as f64;
            let mean = runs.iter().map(|r| r.0).sum::<f64>() / n;
            let rate = np as f64 / mean;
            let mut vs = multi_rate.map_or(String::new(), |m: f64| format!(", {:.3}× cpu-multi", rate / m));
            if let Some(k3) = k3_rate.filter(|_| matches!(backend, Backend::VkFast | Backend::VkFull)) {
                vs += &format!(", {:.1}× vk-k3", rate / k3);
            }
            println!("{} {backend}: {rate:.3e} points/ms ({mean:.1} ms per frame{vs})", frame.name);
            let stages: Vec<StageTimes> = runs.iter().filter_map(|r| r.1).collect();
            if let Some(mean) = StageTimes::mean(&stages) {
                println!("{} {backend} per dispatch: {mean}", frame.name);
            }
            match backend {
                Backend::CpuMulti => multi_rate = Some(rate),
                Backend::VkK3 => k3_rate = Some(rate),
                _ => {}
            }
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
