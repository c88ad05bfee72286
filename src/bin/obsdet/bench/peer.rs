//! `bench --peer patchwork`: Patchwork++ (pypatchworkpp, run by
//! tools/patchwork.py in the test virtual environment) and obsdet on the
//! same LiDAR scans in one run: both times, and how far obsdet's obstacles
//! agree with Patchwork++'s non-ground (Patchwork++ as the reference, not
//! as ground truth).
use super::BenchArgs;
use obsdet::{Backend, Detector, Error, Level, Result};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Precision, recall and F1 of `found` against `reference`, over points.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Agreement {
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
}

/// Points counted by (found, reference): true and false positives, false
/// and true negatives.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counts {
    pub tp: u64,
    pub fp: u64,
    pub fneg: u64,
    pub tn: u64,
}

impl Counts {
    pub fn tally(&mut self, found: bool, reference: bool) {
        match (found, reference) {
            (true, true) => self.tp += 1,
            (true, false) => self.fp += 1,
            (false, true) => self.fneg += 1,
            (false, false) => self.tn += 1,
        }
    }

    pub fn add(&mut self, o: Counts) {
        (self.tp, self.fp, self.fneg, self.tn) = (self.tp + o.tp, self.fp + o.fp, self.fneg + o.fneg, self.tn + o.tn);
    }

    pub fn total(&self) -> u64 {
        self.tp + self.fp + self.fneg + self.tn
    }

    pub fn agreement(&self) -> Agreement {
        let ratio = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        let (precision, recall) = (ratio(self.tp, self.tp + self.fp), ratio(self.tp, self.tp + self.fneg));
        let f1 = if precision + recall == 0.0 { 0.0 } else { 2.0 * precision * recall / (precision + recall) };
        Agreement { precision, recall, f1 }
    }
}

pub fn agreement(found: impl Iterator<Item = (bool, bool)>) -> Agreement {
    let mut c = Counts::default();
    for (f, r) in found {
        c.tally(f, r);
    }
    c.agreement()
}

/// The Python of the test virtual environment (`make venv`), or
/// `OBSDET_PYTHON`.
fn python() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os("OBSDET_PYTHON") {
        return Ok(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/ros-venv/bin/python");
    if venv.exists() {
        return Ok(venv);
    }
    Err(Error::Unsupported(format!(
        "--peer patchwork runs pypatchworkpp: {} is missing (`make venv` installs it), or set OBSDET_PYTHON",
        venv.display()
    )))
}

pub fn run(a: &BenchArgs) -> Result<()> {
    let scans = super::frames_of(&a.inputs)?;
    if let Some(s) = scans.iter().find(|s| obsdet::io::extension_of(s) != "bin") {
        return Err(Error::param("peer", format!("{}: --peer patchwork takes KITTI .bin scans", s.display())));
    }
    let work = super::prepare_out(a, &scans, "peer.md", "peer")?;
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/patchwork.py");
    let out = Command::new(python()?)
        .arg(&script)
        .arg(&work)
        .arg(a.repeat.to_string())
        .args(&scans)
        .output()
        .map_err(|e| Error::io(&script, e))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().last().unwrap_or("no message");
        return Err(Error::Unsupported(format!("Patchwork++ failed: {last}")));
    }
    // Patchwork++ prints a line of its own before the JSON.
    let json = stdout.lines().last().unwrap_or_default();
    let peer: serde_json::Value =
        serde_json::from_str(json).map_err(|e| Error::format("tools/patchwork.py", format!("not JSON: {e}")))?;
    let params = a.method.params_for(None, true)?;
    let mut detector = Detector::new(Backend::CpuFull, params)?;
    let mut rows = vec![];
    for scan in &scans {
        let frame = a.camera.load(scan)?;
        let mut best = f64::INFINITY;
        let mut mask = None;
        for _ in 0..a.repeat {
            let t = Instant::now();
            let d = detector.detect_with(&frame.cloud, Level::Auto)?;
            best = best.min(t.elapsed().as_secs_f64() * 1e3);
            mask = Some(d.mask);
        }
        let mask = mask.expect("repeat ≥ 1");
        let stem = scan.file_stem().unwrap_or_default().to_string_lossy().to_string();
        let indices = obsdet::io::lidar::read_labels(&work.join(format!("{stem}.nonground")))?;
        let mut nonground = vec![false; mask.data.len()];
        for &i in &indices {
            if let Some(n) = nonground.get_mut(i as usize) {
                *n = true;
            }
        }
        let g = agreement(mask.data.iter().zip(&nonground).map(|(&m, &n)| (m != 0, n)));
        let key = scan.display().to_string();
        let pw_ms = peer[&key]["ms"].as_f64().unwrap_or(f64::NAN);
        println!(
            "{}: {} points; obsdet cpu-full {best:.1} ms, Patchwork++ {pw_ms:.1} ms (obsdet at {:.2}× its speed); \
             against Patchwork++'s non-ground: precision {:.3}, recall {:.3}, F1 {:.3}",
            scan.display(),
            frame.cloud.len(),
            pw_ms / best,
            g.precision,
            g.recall,
            g.f1
        );
        rows.push(format!(
            "| {stem} | {} | {best:.1} | {pw_ms:.1} | {:.2} | {:.3} | {:.3} | {:.3} |",
            frame.cloud.len(),
            pw_ms / best,
            g.precision,
            g.recall,
            g.f1
        ));
    }
    let text = format!(
        "# obsdet and Patchwork++ on the same scans\n\nobsdet: cpu-full, level frame (floor estimate), H_T {} m, H_max {} m, \
         θ_T {}°; Patchwork++ 1.4 (pypatchworkpp) with its defaults. Fastest of {} runs each, in this one run. \
         Agreement: obsdet's obstacles against Patchwork++'s non-ground, per point.\n\n\
         | scan | points | obsdet ms | Patchwork++ ms | obsdet's speed ÷ Patchwork++'s | precision | recall | F1 |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |\n{}\n",
        params.ht,
        params.hmax,
        params.theta_deg,
        a.repeat,
        rows.join("\n")
    );
    obsdet::io::atomic::write(&a.out.join("peer.md"), text.as_bytes())
}

#[cfg(test)]
mod tests {
    #[test]
    fn agreement_counts_points() {
        let g = super::agreement([(true, true), (true, false), (false, true), (false, false)].into_iter());
        assert_eq!((g.precision, g.recall, g.f1), (0.5, 0.5, 0.5));
        assert_eq!(super::agreement(std::iter::empty()).f1, 0.0);
    }
}
