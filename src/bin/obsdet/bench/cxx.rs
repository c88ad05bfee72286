//! `obsdet bench --cxx`: the fair baselines against an independent C++
//! version of the same loops (tools/paper_loops.cpp), in one run, on the
//! same frames and parameters: cpu-single against its single-threaded
//! run, cpu-multi against its OpenMP run, best of `--repeat` each, and the
//! C++ mask checked bit for bit against obsdet's. The bench builds the C++
//! with g++ -O3 -march=native -ffp-contract=off -fopenmp. Writes cxx.md.
use super::BenchArgs;
use obsdet::{Backend, Detector, Error, Level, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Builds tools/paper_loops.cpp into `dir`.
fn build(dir: &Path) -> Result<PathBuf> {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/paper_loops.cpp");
    let binary = dir.join("paper_loops");
    let compiler = std::env::var("CXX").unwrap_or_else(|_| "g++".into());
    let out = Command::new(&compiler)
        .args(["-O3", "-march=native", "-ffp-contract=off", "-fopenmp", "-std=c++17", "-o"])
        .arg(&binary)
        .arg(&source)
        .output()
        .map_err(|e| Error::Unsupported(format!("--cxx needs a C++ compiler ({compiler}: {e}; Debian: g++)")))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(Error::Unsupported(format!("{compiler} failed on {}: {}", source.display(), err.trim())));
    }
    Ok(binary)
}

/// The frame file paper_loops reads (format in tools/paper_loops.cpp).
fn frame_file(cloud: &obsdet::Cloud, d: &obsdet::params::Derived) -> Vec<u8> {
    let mut b = b"OBSDETPL".to_vec();
    for v in [cloud.width(), cloud.height()] {
        b.extend(v.to_le_bytes());
    }
    let (w, p) = (d.window, d.predicate);
    for v in [w.c_lo, w.c_hi, w.c_a, p.ht, p.hmax, p.s2] {
        b.extend(v.to_le_bytes());
    }
    for plane in [&cloud.x, &cloud.y, &cloud.z, &cloud.z] {
        plane.iter().for_each(|v| b.extend(v.to_le_bytes()));
    }
    b.extend((0..cloud.len()).map(|i| cloud.is_valid(i) as u8));
    b
}

/// Best of `repeat` detections, ms, and the mask.
fn time(d: &mut Detector, cloud: &obsdet::Cloud, repeat: usize) -> Result<(f64, obsdet::Mask)> {
    let mut best = (f64::INFINITY, None);
    for _ in 0..repeat {
        let t = Instant::now();
        let m = d.detect_with(cloud, Level::Camera)?.mask;
        best = (best.0.min(t.elapsed().as_secs_f64() * 1e3), Some(m));
    }
    Ok((best.0, best.1.expect("repeat ≥ 1")))
}

/// On the frames of the inputs and then on `scenes` (`--scenes`).
pub fn run(a: &BenchArgs, scenes: &[PathBuf]) -> Result<()> {
    let mut frames = super::frames_of(&a.inputs)?;
    frames.extend_from_slice(scenes);
    let work = super::prepare_out(a, &frames, "cxx.md", "cxx")?;
    let binary = build(&work)?;
    let mut t = String::from("# The fair baselines against C++ -O3 loops\n\n");
    t.push_str(
        "The paper's proper-window loops on the same frames and parameters (camera frame), best of the \
         repeats: obsdet's cpu-single and cpu-multi against tools/paper_loops.cpp (g++ -O3 -march=native \
         -ffp-contract=off, OpenMP dynamic over rows). A ratio above 1 means obsdet is slower.\n\n",
    );
    t.push_str("| frame | cpu-single ms | C++ ms | ratio | cpu-multi ms | C++ OpenMP ms | ratio | masks |\n");
    t.push_str("|---|---:|---:|---:|---:|---:|---:|---|\n");
    for path in &frames {
        let frame = super::camera_of(a, scenes, path).load(path)?;
        let params = a.method.params(frame.camera.as_ref())?;
        let stem = path.file_stem().unwrap_or_default().to_string_lossy().to_string();
        let input = work.join(format!("{stem}.bin"));
        obsdet::io::atomic::write(&input, &frame_file(&frame.cloud, &params.derived()))?;
        let (single_ms, single) = time(&mut Detector::new(Backend::CpuSingle, params)?, &frame.cloud, a.repeat)?;
        let (multi_ms, multi) = time(&mut Detector::new(Backend::CpuMulti, params)?, &frame.cloud, a.repeat)?;
        let mask_path = work.join(format!("{stem}.mask"));
        let out = Command::new(&binary)
            .arg(&input)
            .arg(&mask_path)
            .arg(a.repeat.to_string())
            .output()
            .map_err(|e| Error::io(&binary, e))?;
        if !out.status.success() {
            let err = String::from_utf8_lossy(&out.stderr);
            return Err(Error::Unsupported(format!("paper_loops failed on {}: {}", path.display(), err.trim())));
        }
        let json: serde_json::Value =
            serde_json::from_slice(&out.stdout).map_err(|e| Error::format("paper_loops", format!("not JSON: {e}")))?;
        let ms = |k: &str| json[k].as_f64().ok_or_else(|| Error::format("paper_loops", format!("no {k}")));
        let (cxx_single, cxx_multi) = (ms("single_ms")?, ms("multi_ms")?);
        let theirs = std::fs::read(&mask_path).map_err(|e| Error::io(&mask_path, e))?;
        let same = single == multi && theirs == single.data;
        let _ = writeln!(
            t,
            "| {stem} | {single_ms:.1} | {cxx_single:.1} | {:.2}× | {multi_ms:.1} | {cxx_multi:.1} | {:.2}× | {} |",
            single_ms / cxx_single,
            multi_ms / cxx_multi,
            if same { "identical" } else { "DIFFER" }
        );
        println!(
            "obsdet bench --cxx: {stem}: cpu-single {single_ms:.1} ms, C++ {cxx_single:.1} ms; cpu-multi {multi_ms:.1} ms, \
             C++ OpenMP {cxx_multi:.1} ms ({} threads); masks {}",
            json["threads"],
            if same { "identical" } else { "differ" }
        );
        if !same {
            obsdet::io::atomic::write(&a.out.join("cxx.md"), t.as_bytes())?;
            return Err(Error::Unsupported(format!("{stem}: the C++ loops' mask differs from cpu-single's")));
        }
    }
    obsdet::io::atomic::write(&a.out.join("cxx.md"), t.as_bytes())?;
    println!("obsdet bench --cxx: wrote {}", a.out.join("cxx.md").display());
    Ok(())
}
