//! `obsdet eval semantickitti DIR`: ground / non-ground agreement with
//! SemanticKITTI's labels under Patchwork++'s protocol (its paper and
//! repository): ground = road 40, parking 44, sidewalk 48, other-ground
//! 49, lane-marking 60, terrain 72; unlabeled 0, outlier 1 and vegetation
//! 70 left out; every other class non-ground. obsdet's obstacles are its
//! non-ground.
use crate::args::{CameraArgs, MethodArgs};
use clap::{Args, Subcommand};
use obsdet::{Backend, Detector, Error, Level, Result};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct EvalArgs {
    #[command(subcommand)]
    pub dataset: Dataset,
}

#[derive(Subcommand, Debug)]
pub enum Dataset {
    /// A SemanticKITTI sequence folder: velodyne/NNNNNN.bin and
    /// labels/NNNNNN.label (one uint32 a point, the class in its low 16 bits).
    Semantickitti(KittiArgs),
}

#[derive(Args, Debug)]
pub struct KittiArgs {
    /// The sequence folder (holding velodyne/ and labels/).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// At most this many scans, in name order (0: all).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub limit: usize,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub camera: CameraArgs,
}

/// What a SemanticKITTI class is under Patchwork++'s protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Truth {
    Ground,
    NonGround,
    LeftOut,
}

pub fn truth(label: u32) -> Truth {
    match label & 0xffff {
        40 | 44 | 48 | 49 | 60 | 72 => Truth::Ground,
        0 | 1 | 70 => Truth::LeftOut,
        _ => Truth::NonGround,
    }
}

/// Counts of one scan or a sequence.
#[derive(Clone, Copy, Debug, Default)]
struct Counts {
    tp: u64,
    fp: u64,
    fneg: u64,
    tn: u64,
}

impl Counts {
    fn add(&mut self, o: Counts) {
        (self.tp, self.fp, self.fneg, self.tn) = (self.tp + o.tp, self.fp + o.fp, self.fneg + o.fneg, self.tn + o.tn);
    }
    fn line(&self) -> String {
        let ratio = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        let (p, r) = (ratio(self.tp, self.tp + self.fp), ratio(self.tp, self.tp + self.fneg));
        let f1 = if p + r == 0.0 { 0.0 } else { 2.0 * p * r / (p + r) };
        format!(
            "precision {p:.3}, recall {r:.3}, F1 {f1:.3} (non-ground; {} points counted)",
            self.tp + self.fp + self.fneg + self.tn
        )
    }
}

pub fn run(a: EvalArgs) -> Result<()> {
    let Dataset::Semantickitti(k) = a.dataset;
    let (velodyne, labels) = (k.dir.join("velodyne"), k.dir.join("labels"));
    let mut scans = crate::args::frames_in(&velodyne)?;
    scans.retain(|s| obsdet::io::extension_of(s) == "bin");
    if k.limit > 0 {
        scans.truncate(k.limit);
    }
    if scans.is_empty() {
        return Err(Error::format(velodyne.display().to_string(), "no .bin scans"));
    }
    let params = k.method.params_for(None, true)?;
    let mut detector = Detector::new(Backend::CpuFull, params)?;
    let mut all = Counts::default();
    for scan in &scans {
        let label_path = labels.join(format!("{}.label", scan.file_stem().unwrap_or_default().to_string_lossy()));
        let truths = read_truth(&label_path)?;
        let frame = k.camera.load(scan)?;
        if truths.len() != frame.cloud.len() {
            return Err(Error::format(
                label_path.display().to_string(),
                format!("{} labels for the {} points of {}", truths.len(), frame.cloud.len(), scan.display()),
            ));
        }
        let d = detector.detect_with(&frame.cloud, Level::Auto)?;
        let mut c = Counts::default();
        for (&t, &m) in truths.iter().zip(&d.mask.data) {
            match (t, m != 0) {
                (Truth::LeftOut, _) => {}
                (Truth::NonGround, true) => c.tp += 1,
                (Truth::Ground, true) => c.fp += 1,
                (Truth::NonGround, false) => c.fneg += 1,
                (Truth::Ground, false) => c.tn += 1,
            }
        }
        println!("{}: {:.1} ms, {}", scan.display(), d.ms, c.line());
        all.add(c);
    }
    println!("{} scans: {}", scans.len(), all.line());
    Ok(())
}

fn read_truth(path: &Path) -> Result<Vec<Truth>> {
    Ok(obsdet::io::lidar::read_labels(path)?.into_iter().map(truth).collect())
}
