//! `Detector`: a backend and parameters chosen once, then `detect` per frame.
use crate::backend::{Backend, Engine};
use crate::cloud::Cloud;
use crate::cpu;
use crate::error::{Error, Result};
use crate::gpu as vk;
use crate::level::{self, floor, Down, Level, Source, Used};
use crate::method::{Mask, Talukder};
use crate::params::{Derived, Params};
use crate::stages::StageTimes;
use std::time::Instant;

/// A mask with what it cost.
#[derive(Clone, Debug)]
pub struct Detection {
    /// The backend that computed it.
    pub backend: Backend,
    /// One byte a pixel: 1 where an obstacle.
    pub mask: Mask,
    /// Valid points of the input.
    pub valid: usize,
    /// Eq. (7): Σ over valid p of w(p)·h(p) (saturating at `u64::MAX`).
    pub np: u64,
    /// Wall time of the detection, the orientation (`level.ms`) and the
    /// count of `valid` and `np` included, milliseconds.
    pub ms: f64,
    /// The frame the heights were measured in, and how it was found.
    pub level: Used,
    /// GPU time of each stage (Vulkan backends with timestamps).
    pub stages: Option<StageTimes>,
}

impl Detection {
    /// Eq. (7) throughput.
    pub fn points_per_ms(&self) -> f64 {
        if self.ms > 0.0 {
            self.np as f64 / self.ms
        } else {
            0.0
        }
    }
}

/// A backend chosen once, with its parameters and, for Vulkan, its device: `detect` gives a mask per cloud.
pub struct Detector {
    backend: Backend,
    params: Params,
    derived: Derived,
    /// The device of a vk backend, opened once.
    engine: Option<vk::Engine>,
    /// The orientation of `detect` calls.
    level: Level,
    /// The last floor estimate, for frames of `Level::Auto` without one.
    last_auto: Option<Down>,
    /// The level-frame coordinates of the current frame, reused.
    leveled: Cloud,
    /// cpu-full's grid and marks, reused.
    full: cpu::full::Full,
    /// The cpu backend's tables and marks, reused.
    proper: cpu::proper::Proper,
    /// The floor estimate's subsamples, reused.
    floor: floor::Buffers,
    /// Whether `leveled` holds the last detection's points (it was not in
    /// the camera frame).
    leveled_current: bool,
    /// The threads of this detector's parallel work, when bounded
    /// ([`Detector::set_threads`]); otherwise rayon's global pool.
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
}

impl Detector {
    /// A detector; a vk backend opens its device here, with the options
    /// of the `OBSDET_VK_*` environment read once ([`vk::Options::from_env`]).
    /// A CPU backend reads none of them.
    pub fn new(backend: Backend, params: Params) -> Result<Self> {
        let options = match backend.kernel() {
            Some(_) => vk::Options::from_env()?,
            None => vk::Options::default(),
        };
        Self::with_vulkan(backend, params, &options)
    }

    /// A Vulkan backend on the device and layout `options` choose.
    pub fn with_vulkan(backend: Backend, params: Params, options: &vk::Options) -> Result<Self> {
        params.validate()?;
        backend.policy().check()?;
        let engine = match backend.kernel() {
            Some(_) => Some(vk::Engine::new(options)?),
            None => None,
        };
        let leveled = Cloud::new(1, 1, vec![f32::NAN], vec![f32::NAN], vec![f32::NAN])?;
        Ok(Detector {
            backend,
            params,
            derived: params.derived(),
            engine,
            pool: None,
            level: Level::Camera,
            last_auto: None,
            leveled,
            full: cpu::full::Full::new(),
            proper: Default::default(),
            floor: floor::Buffers::default(),
            leveled_current: false,
        })
    }

    /// The orientation of the next `detect` calls (default: the camera
    /// frame). A backend that does not [take the level
    /// frame](Backend::takes_level) refuses anything but `Level::Camera`.
    pub fn set_level(&mut self, level: Level) -> Result<()> {
        self.check_level(level)?;
        self.level = level;
        Ok(())
    }

    /// The last detection's points in the level frame (NaN where the
    /// camera-frame point is invalid), `None` when it was in the camera
    /// frame: the objects, scan and grid of that detection take them
    /// ([`crate::obstacles::Scene::with_level_cloud`]) instead of rotating
    /// the cloud again.
    pub fn level_cloud(&self) -> Option<&Cloud> {
        self.leveled_current.then_some(&self.leveled)
    }

    /// The frame heights are measured in (camera, a given down vector, or the floor estimate).
    pub fn level(&self) -> Level {
        self.level
    }

    fn check_level(&self, level: Level) -> Result<()> {
        match level {
            Level::Camera => Ok(()),
            _ => self.backend.check_takes_level(),
        }
    }

    /// Resolves `level` for this frame and, with `rotate`, rotates the
    /// cloud into `self.leveled` when it is not the camera frame (without,
    /// the backend rotates it in a pass of its own).
    fn orient(&mut self, cloud: &Cloud, level: Level, rotate: bool) -> Result<Used> {
        self.check_level(level)?;
        let start = Instant::now();
        let given =
            |source, down: Down, plane, note| Used { source, down, rotation: down.rotation(), plane, note, ms: 0.0 };
        let mut used = match level {
            Level::Camera => Used::camera(),
            Level::Given(down) => given(Source::Given, down, None, None),
            Level::Auto => match floor::estimate_with(cloud, &mut self.floor) {
                Ok(plane) => {
                    self.last_auto = Some(plane.down());
                    given(Source::Auto, plane.down(), Some(plane), None)
                }
                Err(why) => match self.last_auto {
                    Some(down) => given(Source::Auto, down, None, Some(format!("{why}; the last estimate is kept"))),
                    None => Used { note: Some(format!("{why}; the camera frame is used")), ..Used::camera() },
                },
            },
        };
        self.leveled_current = false;
        if rotate && !used.is_camera() {
            level::rotate_into(cloud, &used.rotation, &mut self.leveled)?;
            self.leveled_current = true;
        }
        used.ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(used)
    }

    /// The backend it runs.
    pub fn backend(&self) -> Backend {
        self.backend
    }
    /// Its parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// New parameters for the next frames (another camera's focal, say);
    /// buffers and the device are kept.
    pub fn set_params(&mut self, params: Params) -> Result<()> {
        params.validate()?;
        self.params = params;
        self.derived = params.derived();
        Ok(())
    }

    /// The Vulkan engine of a vk backend.
    pub fn engine(&mut self) -> Option<&mut vk::Engine> {
        self.engine.as_mut()
    }

    /// Detects in the orientation set by [`Detector::set_level`].
    pub fn detect(&mut self, cloud: &Cloud) -> Result<Detection> {
        self.detect_with(cloud, self.level)
    }

    /// Bounds the threads this detector's parallel work uses to `n` (a
    /// robot keeps cores for its other nodes); 0 goes back to rayon's
    /// global pool (every core, or `RAYON_NUM_THREADS`).
    pub fn set_threads(&mut self, n: usize) -> Result<()> {
        self.pool = match n {
            0 => None,
            n => Some(std::sync::Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .thread_name(|k| format!("obsdet-{k}"))
                    .build()
                    .map_err(|e| Error::Unsupported(format!("{n} threads: {e}")))?,
            )),
        };
        Ok(())
    }

    /// The threads of the bounded pool, or of the global one.
    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
    }

    /// Runs `f` on this detector's threads.
    pub fn install<T: Send>(&self, f: impl FnOnce() -> T + Send) -> T {
        match &self.pool {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }

    /// Detects with the orientation of this call.
    pub fn detect_with(&mut self, cloud: &Cloud, level: Level) -> Result<Detection> {
        match self.pool.clone() {
            Some(pool) => pool.install(|| self.detect_here(cloud, level)),
            None => self.detect_here(cloud, level),
        }
    }

    fn detect_here(&mut self, cloud: &Cloud, level: Level) -> Result<Detection> {
        let policy = self.backend.policy();
        if policy.is_projected() && !cloud.is_organized() {
            return Err(Error::Unsupported(format!(
                "backend {} needs an organized cloud (image rows and columns) for its {policy} windows, \
                 but this cloud is unorganized (HEIGHT 1); use cpu-full",
                self.backend
            )));
        }
        if cloud.is_scanner() && policy.is_projected() {
            return Err(Error::Unsupported(format!(
                "backend {} uses the paper's {policy} windows, which assume a pinhole image; a scanner's cloud \
                 (valid by range, all around) takes the full definition only: use cpu-full",
                self.backend
            )));
        }
        let start = Instant::now();
        // Counted in the time: every detection pays for its report. Its pass
        // needs no orientation, so with a given one it runs beside the
        // rotation. Beside the detection it cost more than it saved (the
        // grid's passes split their work by thread).
        let window = self.derived.window;
        let report = || crate::window::valid_and_work(cloud, &window);
        // cpu-full (and cpu, which runs it first) rotates the cloud in the
        // pass that surveys its grid: one read of the cloud, not two.
        let engine = self.backend.engine();
        let rotate = !matches!(engine, Engine::CpuFull | Engine::CpuProper);
        let (used, report) = match level {
            // In the camera frame cpu-full's grid (which `cpu` builds
            // first) holds exactly the valid points: the report reads them
            // after the search (`None` here), not every pixel (KITTI's
            // stereo frame: 0.93 of its time, 0.92 of its CPU time; Kinect
            // frames 0.98 of their CPU time).
            Level::Camera if !rotate => (self.orient(cloud, level, rotate)?, None),
            Level::Camera => (self.orient(cloud, level, rotate)?, Some(report())),
            // The floor estimate copies this frame's valid points: the
            // report reads those, not every pixel (KITTI's stereo frame, a
            // fifth of its pixels valid: 0.95–0.97 of the level frame's
            // time; Kinect frames, mostly valid: no change).
            Level::Auto => {
                let used = self.orient(cloud, level, rotate)?;
                (used, Some(crate::window::valid_and_work_of(cloud, &window, &self.floor.valid_points())))
            }
            Level::Given(_) => {
                let (used, report) = rayon::join(|| self.orient(cloud, level, rotate), report);
                (used?, Some(report))
            }
        };
        let rule = Talukder(self.derived.predicate);
        let (consts, c) = (&self.derived.window, &self.derived.predicate);
        let (mask, stages) = match (engine, rotate || used.is_camera()) {
            (_, true) => self.detect_rotated(cloud, &used, &rule)?,
            // Rotated by cpu-full (cpu runs it first), into `leveled`.
            (Engine::CpuProper, false) => {
                let leveled = &mut self.leveled;
                let (full, partner) = self.full.detect_level_with_partners(cloud, &used.rotation, leveled, c)?;
                self.leveled_current = true;
                (self.proper.detect_within(cloud, leveled, consts, c, full, partner), None)
            }
            // Only cpu-full is left: `rotate` is false for it and cpu alone.
            (_, false) => {
                let mask = self.full.detect_level(cloud, &used.rotation, &mut self.leveled, c)?;
                self.leveled_current = true;
                (mask, None)
            }
        };
        let (valid, np) =
            report.unwrap_or_else(|| crate::window::valid_and_work_of(cloud, &window, &[self.full.points()]));
        let ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(Detection { backend: self.backend, mask, valid, np, ms, stages, level: used })
    }

    /// The mask in the camera frame, or in the level frame that
    /// [`Detector::orient`] rotated the cloud into.
    fn detect_rotated(&mut self, cloud: &Cloud, used: &Used, rule: &Talukder) -> Result<(Mask, Option<StageTimes>)> {
        let policy = self.backend.policy();
        let consts = &self.derived.window;
        let leveled = (!used.is_camera()).then_some(&self.leveled);
        let pts = leveled.unwrap_or(cloud);
        Ok(match (self.backend.engine(), &mut self.engine) {
            (Engine::CpuProper, _) => {
                let c = &self.derived.predicate;
                let (full, partner) = self.full.detect_with_partners(cloud, pts, c);
                (self.proper.detect_within(cloud, pts, consts, c, full, partner), None)
            }
            (Engine::CpuFull, _) => (self.full.detect(cloud, pts, &self.derived.predicate), None),
            (Engine::CpuSingle, _) => (cpu::single::detect(cloud, pts, policy, consts, rule), None),
            (Engine::CpuMulti, _) => (cpu::multi::detect(cloud, pts, policy, consts, rule), None),
            (Engine::Vulkan(kernel), Some(engine)) => engine.run(kernel, cloud, leveled, &self.derived)?,
            // Detector::new opens the engine of every vk backend.
            (Engine::Vulkan(_), None) => return Err(Error::Backend(format!("{} has no Vulkan engine", self.backend))),
        })
    }
}

/// A frame submitted by [`Pipelined::push`] and not yet returned.
struct Pending {
    ticket: vk::Ticket,
    level: Used,
    valid: usize,
    np: u64,
    start: Instant,
}

/// Up to `depth` frames in flight on a vk backend: the host stages frame
/// n+1 and reads frame n−1 back while the device computes frame n, so a
/// stream's throughput is bounded by its slowest stage rather than their
/// sum. Masks come back in submission order, equal to one-shot `detect`.
/// On a CPU backend every push returns its detection at once.
pub struct Pipelined<'a> {
    detector: &'a mut Detector,
    depth: usize,
    pending: std::collections::VecDeque<Pending>,
}

impl Detector {
    /// A stream with up to `depth` frames in flight (1 ..= the engine's
    /// slots, 3).
    pub fn pipelined(&mut self, depth: usize) -> Result<Pipelined<'_>> {
        let slots = self.engine.as_ref().map_or(1, vk::Engine::slots);
        if depth == 0 || depth > slots {
            return Err(Error::param("depth", format!("{depth} frames in flight: 1 to {slots}")));
        }
        Ok(Pipelined { detector: self, depth, pending: Default::default() })
    }
}

impl Pipelined<'_> {
    /// Submits `cloud` in the detector's orientation; returns the oldest
    /// frame's detection once `depth` frames are in flight (its `ms` is the
    /// latency from its push).
    pub fn push(&mut self, cloud: &Cloud) -> Result<Option<Detection>> {
        let level = self.detector.level;
        self.push_with(cloud, level)
    }

    /// [`Pipelined::push`] with the orientation of this frame.
    pub fn push_with(&mut self, cloud: &Cloud, level: Level) -> Result<Option<Detection>> {
        let d = &mut *self.detector;
        let Some(kernel) = d.backend.kernel().filter(|_| d.engine.is_some()) else {
            return d.detect_with(cloud, level).map(Some);
        };
        let start = Instant::now();
        let used = d.orient(cloud, level, true)?;
        let engine = d.engine.as_mut().ok_or_else(|| Error::Backend(format!("{} has no Vulkan engine", d.backend)))?;
        let leveled = (!used.is_camera()).then_some(&d.leveled);
        let ticket = engine.submit(kernel, cloud, leveled, &d.derived)?;
        let (valid, np) = crate::window::valid_and_work(cloud, &d.derived.window);
        self.pending.push_back(Pending { ticket, level: used, valid, np, start });
        if self.pending.len() >= self.depth {
            return self.pop().map(Some);
        }
        Ok(None)
    }

    /// Every frame still in flight, oldest first.
    pub fn finish(mut self) -> Result<Vec<Detection>> {
        let mut out = vec![];
        while !self.pending.is_empty() {
            out.push(self.pop()?);
        }
        Ok(out)
    }

    // Without the `vulkan` feature no frame is ever pending (a ticket
    // cannot exist), so what follows the pop is unreachable there.
    #[cfg_attr(not(feature = "vulkan"), allow(unreachable_code, unused_variables))]
    fn pop(&mut self) -> Result<Detection> {
        let p = self.pending.pop_front().expect("a pending frame");
        let d = &mut *self.detector;
        let engine = d.engine.as_mut().expect("a vk backend");
        let (mask, stages) = engine.wait(p.ticket)?;
        Ok(Detection {
            backend: d.backend,
            mask,
            valid: p.valid,
            np: p.np,
            ms: p.start.elapsed().as_secs_f64() * 1e3,
            stages,
            level: p.level,
        })
    }
}

impl Drop for Pipelined<'_> {
    /// Frames never collected are waited on and dropped, so the engine's
    /// slots are free again.
    fn drop(&mut self) {
        while !self.pending.is_empty() {
            let _ = self.pop();
        }
    }
}

/// Eq. (7) of the paper for a cloud ([`crate::window::valid_and_work`]).
pub fn np(cloud: &Cloud, derived: &Derived) -> u64 {
    crate::window::valid_and_work(cloud, &derived.window).1
}
