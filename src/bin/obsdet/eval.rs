//! `obsdet eval semantickitti DIR`: ground / non-ground agreement with
//! SemanticKITTI's labels under Patchwork++'s protocol (its paper and
//! repository): ground = road 40, parking 44, sidewalk 48, other-ground
//! 49, lane-marking 60, terrain 72; unlabeled 0, outlier 1 and vegetation
//! 70 left out; every other class non-ground. obsdet's obstacles are its
//! non-ground.
use crate::args::{CameraArgs, MethodArgs};
use crate::bench::peer::Counts;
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

/// One line of counts: non-ground precision, recall and F1.
fn line(c: &Counts) -> String {
    let g = c.agreement();
    format!(
        "precision {:.3}, recall {:.3}, F1 {:.3} (non-ground; {} points counted)",
        g.precision,
        g.recall,
        g.f1,
        c.total()
    )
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
        for (&t, &m) in truths.iter().zip(&d.mask.data).filter(|(&t, _)| t != Truth::LeftOut) {
            c.tally(m != 0, t == Truth::NonGround);
        }
        println!("{}: {:.1} ms, {}", scan.display(), d.ms, line(&c));
        all.add(c);
    }
    println!("{} scans: {}", scans.len(), line(&all));
    Ok(())
}

fn read_truth(path: &Path) -> Result<Vec<Truth>> {
    Ok(obsdet::io::lidar::read_labels(path)?.into_iter().map(truth).collect())
}
