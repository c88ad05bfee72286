//! `Detector`: a backend and parameters chosen once, then `detect` per frame.
use crate::backend::Backend;
use crate::cloud::Cloud;
use crate::cpu;
use crate::error::{Error, Result};
use crate::method::{Mask, Talukder};
use crate::params::{Derived, Params};
use crate::vk::{self, StageTimes};
use std::time::Instant;

/// A mask with what it cost.
#[derive(Clone, Debug)]
pub struct Detection {
    pub backend: Backend,
    pub mask: Mask,
    /// Valid points of the input.
    pub valid: usize,
    /// Eq. (7): Σ over valid p of w(p)·h(p).
    pub np: u64,
    /// Wall time of the detection alone, milliseconds.
    pub ms: f64,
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

pub struct Detector {
    backend: Backend,
    params: Params,
    derived: Derived,
    /// The device of a vk backend, opened once.
    engine: Option<vk::Engine>,
}

impl Detector {
    /// A detector; a vk backend opens its device here (device and
    /// validation from `OBSDET_VK_DEVICE` / `OBSDET_VK_VALIDATION`).
    pub fn new(backend: Backend, params: Params) -> Result<Self> {
        Self::with_vulkan(backend, params, &vk::Options::from_env()?)
    }

    pub fn with_vulkan(backend: Backend, params: Params, options: &vk::Options) -> Result<Self> {
        params.validate()?;
        backend.policy().check()?;
        let engine = match backend.kernel() {
            Some(_) => Some(vk::Engine::new(options)?),
            None => None,
        };
        Ok(Detector { backend, params, derived: params.derived(), engine })
    }

    pub fn backend(&self) -> Backend {
        self.backend
    }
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

    pub fn detect(&mut self, cloud: &Cloud) -> Result<Detection> {
        let policy = self.backend.policy();
        if policy.is_projected() && !cloud.is_organized() {
            return Err(Error::Unsupported(format!(
                "backend {} needs an organized cloud (image rows and columns) for its {policy} windows, \
                 but this cloud is unorganized (HEIGHT 1); use cpu-full",
                self.backend
            )));
        }
        let rule = Talukder(self.derived.predicate);
        let consts = &self.derived.window;
        let start = Instant::now();
        let (mask, stages) = match (self.backend, &mut self.engine) {
            (Backend::Cpu, _) => (cpu::fast::detect(cloud, consts, &self.derived.predicate), None),
            (Backend::CpuFull, _) => (cpu::full::detect(cloud, &self.derived.predicate), None),
            (Backend::CpuSingle, _) => (cpu::single::detect(cloud, policy, consts, &rule), None),
            (Backend::CpuMulti | Backend::CpuK1 | Backend::CpuK2, _) => {
                (cpu::multi::detect(cloud, policy, consts, &rule), None)
            }
            (b, engine) => match (b.kernel(), engine) {
                (Some(kernel), Some(engine)) => engine.run(kernel, cloud, &self.derived)?,
                // Detector::new opens the engine of every vk backend.
                _ => return Err(Error::Backend(format!("{b} has no Vulkan engine"))),
            },
        };
        let ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(Detection {
            backend: self.backend,
            mask,
            valid: cloud.valid_count(),
            np: np(cloud, &self.derived),
            ms,
            stages,
        })
    }
}

/// A frame submitted by [`Pipelined::push`] and not yet returned.
struct Pending {
    ticket: vk::Ticket,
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
    /// Submits `cloud`; returns the oldest frame's detection once `depth`
    /// frames are in flight (its `ms` is the latency from its push).
    pub fn push(&mut self, cloud: &Cloud) -> Result<Option<Detection>> {
        let d = &mut *self.detector;
        let (Some(kernel), Some(engine)) = (d.backend.kernel(), d.engine.as_mut()) else {
            return d.detect(cloud).map(Some);
        };
        let start = Instant::now();
        let ticket = engine.submit(kernel, cloud, &d.derived)?;
        self.pending.push_back(Pending { ticket, valid: cloud.valid_count(), np: np(cloud, &d.derived), start });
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

/// Eq. (7) of the paper for a cloud.
pub fn np(cloud: &Cloud, derived: &Derived) -> u64 {
    let k = cloud.width().max(cloud.height());
    (0..cloud.len()).filter(|&i| cloud.is_valid(i)).map(|i| derived.window.work(cloud.z[i], k)).sum()
}
