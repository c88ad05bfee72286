//! The paper's options for the method's gravity assumption, side by side
//! (its Section 2): option 1 (camera frame, proper windows: the paper's
//! results), the camera frame with the full definition, option 3 (level
//! frame, proper windows) and option 4 (level frame, full definition).
//! Each with its obstacles, the share of the estimated floor plane's
//! points it marks, and its time as a running detector pays it: after one
//! untimed detection (a detector's first frame of a size pays for its
//! buffers, once a stream), the level options estimating the floor in
//! every detection (`Level::Auto`, the default detection).
use super::record::OptionRun;
use obsdet::level::floor::Plane;
use obsdet::{Backend, Cloud, Detector, Level, Params, Result};
use std::fmt::Write as _;

/// (option, backend, level frame?)
pub const OPTIONS: [(&str, Backend, bool); 4] = [
    ("1: camera, proper", Backend::Cpu, false),
    ("camera, full", Backend::CpuFull, false),
    ("3: level, proper", Backend::Cpu, true),
    ("4: level, full", Backend::CpuFull, true),
];

/// One frame under the four options, each detected once untimed, then
/// `repeat` times. The level frame is the floor estimate's, made in each
/// detection (the camera frame without one).
pub fn run(frame: usize, cloud: &Cloud, params: Params, repeat: usize) -> Result<Vec<OptionRun>> {
    // The plane the level options find too (the same estimate), for the
    // floor share of every option.
    let plane = obsdet::level::floor::estimate(cloud).ok();
    let mut rows = vec![];
    for (option, backend, leveled) in OPTIONS {
        let mut d = Detector::new(backend, params)?;
        let level = if leveled { Level::Auto } else { Level::Camera };
        let mut last = d.detect_with(cloud, level)?;
        let mut ms = vec![];
        for _ in 0..repeat.max(1) {
            last = d.detect_with(cloud, level)?;
            ms.push(last.ms);
        }
        rows.push(OptionRun {
            frame,
            option: option.into(),
            backend: backend.name().into(),
            frame_of_heights: if last.level.is_camera() { "camera" } else { "level" }.into(),
            obstacles: last.mask.count(),
            floor_marked: plane.map(|p| floor_share(cloud, &p, &last.mask)),
            best_ms: ms.iter().copied().fold(f64::INFINITY, f64::min),
            mean_ms: ms.iter().sum::<f64>() / ms.len() as f64,
        });
    }
    Ok(rows)
}

/// The share of the plane's points (within its tolerance) marked.
fn floor_share(cloud: &Cloud, plane: &Plane, mask: &obsdet::Mask) -> f64 {
    let on: Vec<usize> = (0..cloud.len()).filter(|&i| cloud.is_valid(i) && plane.holds(cloud.point(i))).collect();
    on.iter().filter(|&&i| mask.data[i] != 0).count() as f64 / on.len().max(1) as f64
}

/// `options.md`: per frame, the four options.
pub fn table(r: &super::record::Record) -> String {
    let mut s = String::from(
        "# The paper's options (Section 2): camera frame against level frame\n\n\
         Option 1 is the paper's (heights along the camera's y axis); options 3 and 4 measure them along\n\
         gravity, from the floor estimate. \"floor marked\": the share of the estimated floor plane's points\n\
         that are obstacles. Times: best and mean of the repeats after one untimed detection (a detector's\n\
         first frame pays for its buffers, once a stream); the level options estimate the floor in each\n\
         detection, as the default detection does.\n\n\
         | frame | option | backend | heights | obstacles | floor marked | best ms | mean ms |\n\
         |---|---|---|---|---:|---:|---:|---:|\n",
    );
    for o in &r.options {
        let name = r.frames.get(o.frame).map_or("?".into(), |f| f.path.clone());
        let name = std::path::Path::new(&name).file_name().map_or(name.clone(), |n| n.to_string_lossy().to_string());
        writeln!(
            s,
            "| {name} | {} | {} | {} | {} | {} | {:.2} | {:.2} |",
            o.option,
            o.backend,
            o.frame_of_heights,
            o.obstacles,
            o.floor_marked.map_or("no floor".into(), |f| format!("{:.1} %", 100.0 * f)),
            o.best_ms,
            o.mean_ms
        )
        .unwrap();
    }
    s
}
