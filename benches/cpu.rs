//! CPU backends on the shared Kinect frames, in points/ms (Eq. 7).
//! Criterion's throughput is elements/s = 1000 × points/ms; the bench also
//! prints points/ms per backend and the multi/single ratio.
//! `OBSDET_BENCH_FRAMES=milk,tum` picks frames (default: all three).
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use obsdet::io::{self, CameraFile, ImageOptions};
use obsdet::{Backend, Cloud, Detector, Params, Preset};
use std::path::PathBuf;
use std::time::Duration;

fn frames() -> Vec<(&'static str, Cloud)> {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/kinect");
    let kinect = CameraFile { fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5, depth_scale: 1000.0, baseline: None };
    let wanted = std::env::var("OBSDET_BENCH_FRAMES").unwrap_or_else(|_| "milk,tum,grabber".into());
    let all = [
        ("milk", "milk_cartoon_depth_mm.png", kinect.clone()),
        ("tum", "tum_depth.png", CameraFile { depth_scale: 5000.0, ..kinect.clone() }),
        ("grabber", "grabber_depth_mm.tiff", CameraFile { cx: 320.0, cy: 240.0, ..kinect }),
    ];
    all.into_iter()
        .filter(|(name, ..)| wanted.split(',').any(|w| w == *name))
        .filter_map(|(name, file, camera)| {
            let path = data.join(file);
            let frame = io::load(&path, &ImageOptions { camera: Some(camera), disparity: false });
            match frame {
                Ok(f) => Some((name, f.cloud)),
                Err(e) => {
                    eprintln!("skipping {name}: {e}");
                    None
                }
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let params = Params { focal: 525.0, ..Preset::Kinect.params() };
    for (name, cloud) in frames() {
        let mut group = c.benchmark_group(format!("kinect/{name}"));
        group.sample_size(10).warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_secs(1));
        let mut rates = vec![];
        for backend in [Backend::CpuSingle, Backend::CpuMulti] {
            let mut detector = Detector::new(backend, params).unwrap();
            let np = detector.detect(&cloud).unwrap().np;
            group.throughput(Throughput::Elements(np));
            let mut ms = vec![];
            group.bench_with_input(BenchmarkId::from_parameter(backend), &cloud, |b, cloud| {
                b.iter(|| ms.push(detector.detect(cloud).unwrap().ms))
            });
            let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
            println!("{name} {backend}: {:.3e} points/ms ({mean:.1} ms per frame)", np as f64 / mean);
            rates.push(np as f64 / mean);
        }
        println!("{name}: cpu-multi / cpu-single = {:.2}×", rates[1] / rates[0]);
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
