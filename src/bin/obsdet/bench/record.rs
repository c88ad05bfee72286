//! What a bench run measured (`report.json`) and the paper's tables
//! computed from it. The Markdown files are written from these rows only,
//! so the JSON and the tables cannot disagree.
use obsdet::stages::StageTimes;
use serde::{Deserialize, Serialize};

#[derive(Debug, Default, Serialize, Deserialize)]
pub struct Record {
    /// True until every planned run finished (Ctrl-C, an error or a kill
    /// leaves it true).
    pub partial: bool,
    pub runs_planned: usize,
    pub runs_done: usize,
    pub system: System,
    pub backends: Vec<String>,
    pub reference: Option<String>,
    pub repeat: usize,
    pub frames: Vec<FrameInfo>,
    pub runs: Vec<Run>,
    pub table_iv: Vec<TimeRow>,
    pub table_ii: Vec<ThroughputRow>,
    pub fidelity: Vec<FidelityRow>,
    /// vk backends chosen automatically (no --backends) that failed, with
    /// the error: the bench went on without them.
    #[serde(default)]
    pub dropped: Vec<Dropped>,
    /// The paper's options per frame (camera/level frame, proper/full).
    #[serde(default)]
    pub options: Vec<OptionRun>,
}

/// One frame under one of the paper's options (`options.md`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OptionRun {
    pub frame: usize,
    pub option: String,
    pub backend: String,
    /// "level", or "camera" (also for a level option on a frame without a
    /// floor estimate).
    pub frame_of_heights: String,
    pub obstacles: usize,
    /// Share of the estimated floor plane's points marked; none without one.
    pub floor_marked: Option<f64>,
    /// Best and mean of the repeats, after one untimed detection.
    pub best_ms: f64,
    pub mean_ms: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Dropped {
    pub backend: String,
    pub error: String,
}

#[derive(Debug, Default, Serialize, Deserialize)]
pub struct System {
    pub obsdet: String,
    pub git_revision: String,
    pub cpu: String,
    pub threads: usize,
    /// The Vulkan devices the vk backends ran on.
    pub devices: Vec<Device>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Device {
    pub name: String,
    pub kind: String,
    pub driver: String,
    pub api_version: String,
    pub subgroup_size: u32,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FrameInfo {
    pub log: String,
    pub path: String,
    pub width: u32,
    pub height: u32,
    pub valid: usize,
    /// Eq. (7) for this frame and its parameters.
    pub np: u64,
    pub ht: f64,
    pub hmax: f64,
    pub theta_deg: f64,
    pub focal: f64,
}

/// One backend on one frame, `repeat` times.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Run {
    /// Index into `frames`.
    pub frame: usize,
    pub backend: String,
    pub obstacles: usize,
    /// Wall time of each repetition.
    pub ms: Vec<f64>,
    /// GPU stage times of each repetition (vk backends with timestamps).
    pub stages: Vec<Stages>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Stages {
    pub upload_ms: f64,
    pub compute_ms: f64,
    pub readback_ms: f64,
    /// Each dispatch: its pass (shader) name and milliseconds.
    #[serde(default)]
    pub dispatch_ms: Vec<(String, f64)>,
}

impl From<StageTimes> for Stages {
    fn from(s: StageTimes) -> Self {
        Stages {
            upload_ms: s.upload_ns * 1e-6,
            compute_ms: s.compute_ns * 1e-6,
            readback_ms: s.readback_ns * 1e-6,
            dispatch_ms: s.dispatches().iter().map(|&(n, t)| (n.to_string(), t * 1e-6)).collect(),
        }
    }
}

/// Table IV: one log and backend.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TimeRow {
    pub log: String,
    pub backend: String,
    pub frames: usize,
    pub mean_ms: f64,
    pub max_ms: f64,
    pub min_ms: f64,
    /// cpu-single's mean on this log over this backend's; None without cpu-single.
    pub speedup: Option<f64>,
    /// Mean GPU stage times (vk backends).
    pub stages: Option<Stages>,
}

/// Table II: one backend over every frame.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ThroughputRow {
    pub backend: String,
    /// Mean over runs of np / ms.
    pub points_per_ms: f64,
    pub speedup: Option<f64>,
}

/// One log and backend against the reference.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FidelityRow {
    pub log: String,
    pub backend: String,
    pub frames: usize,
    pub reference_pixels: usize,
    pub found: usize,
    /// found / reference_pixels (1 when the reference found nothing).
    pub recall: f64,
    /// Pixels the backend marks that the reference does not: 0 for every
    /// projected policy against `full`.
    pub extra: usize,
}

/// Per frame and backend, what the reference comparison counted.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Agreement {
    pub frame: usize,
    pub backend: String,
    pub reference_pixels: usize,
    pub found: usize,
    pub extra: usize,
}

pub const BASELINE: &str = "cpu-single";

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| sum / n as f64)
}

impl Record {
    /// Logs in the order their first frame appeared.
    pub fn logs(&self) -> Vec<String> {
        let mut logs: Vec<String> = vec![];
        for f in &self.frames {
            if !logs.contains(&f.log) {
                logs.push(f.log.clone());
            }
        }
        logs
    }

    fn runs_of<'a>(&'a self, log: Option<&'a str>, backend: &'a str) -> impl Iterator<Item = &'a Run> + 'a {
        self.runs.iter().filter(move |r| r.backend == backend && log.is_none_or(|l| self.frames[r.frame].log == l))
    }

    /// Recomputes both tables from the runs; fidelity from `agreements`.
    pub fn tabulate(&mut self, agreements: &[Agreement]) {
        let logs = self.logs();
        let mut table_iv = vec![];
        for log in &logs {
            let baseline = mean(self.runs_of(Some(log), BASELINE).flat_map(|r| r.ms.iter().copied()));
            for backend in &self.backends {
                let ms: Vec<f64> = self.runs_of(Some(log), backend).flat_map(|r| r.ms.iter().copied()).collect();
                let Some(mean_ms) = mean(ms.iter().copied()) else { continue };
                let stages: Vec<Stages> = self.runs_of(Some(log), backend).flat_map(|r| r.stages.clone()).collect();
                table_iv.push(TimeRow {
                    log: log.clone(),
                    backend: backend.clone(),
                    frames: self.runs_of(Some(log), backend).count(),
                    mean_ms,
                    max_ms: ms.iter().copied().fold(f64::MIN, f64::max),
                    min_ms: ms.iter().copied().fold(f64::MAX, f64::min),
                    speedup: baseline.map(|b| b / mean_ms),
                    stages: (!stages.is_empty()).then(|| Stages {
                        upload_ms: mean(stages.iter().map(|s| s.upload_ms)).unwrap(),
                        compute_ms: mean(stages.iter().map(|s| s.compute_ms)).unwrap(),
                        readback_ms: mean(stages.iter().map(|s| s.readback_ms)).unwrap(),
                        // One backend: the same passes in every run.
                        dispatch_ms: (stages[0].dispatch_ms.iter().enumerate())
                            .map(|(i, (name, _))| {
                                (
                                    name.clone(),
                                    mean(stages.iter().filter_map(|s| s.dispatch_ms.get(i).map(|d| d.1))).unwrap(),
                                )
                            })
                            .collect(),
                    }),
                });
            }
        }
        let throughput = |backend: &str| {
            mean(self.runs_of(None, backend).flat_map(|r| {
                let np = self.frames[r.frame].np as f64;
                r.ms.iter().map(move |ms| if *ms > 0.0 { np / ms } else { 0.0 })
            }))
        };
        let baseline = throughput(BASELINE);
        let table_ii = self
            .backends
            .iter()
            .filter_map(|b| {
                throughput(b).map(|points_per_ms| ThroughputRow {
                    backend: b.clone(),
                    points_per_ms,
                    speedup: baseline.filter(|b| *b > 0.0).map(|b| points_per_ms / b),
                })
            })
            .collect();
        let mut fidelity = vec![];
        for log in &logs {
            for backend in &self.backends {
                let rows: Vec<&Agreement> =
                    agreements.iter().filter(|a| &a.backend == backend && &self.frames[a.frame].log == log).collect();
                if rows.is_empty() {
                    continue;
                }
                let reference_pixels = rows.iter().map(|a| a.reference_pixels).sum();
                let found = rows.iter().map(|a| a.found).sum();
                fidelity.push(FidelityRow {
                    log: log.clone(),
                    backend: backend.clone(),
                    frames: rows.len(),
                    reference_pixels,
                    found,
                    recall: if reference_pixels > 0 { found as f64 / reference_pixels as f64 } else { 1.0 },
                    extra: rows.iter().map(|a| a.extra).sum(),
                });
            }
        }
        self.table_iv = table_iv;
        self.table_ii = table_ii;
        self.fidelity = fidelity;
    }
}
