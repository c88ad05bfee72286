//! Method parameters (H_T, H_max, θ_T, f), the paper's Table I presets and
//! the f32 constants every backend derives from them (docs/method.md).
use crate::error::{Error, Result};
use crate::window::WindowConsts;

/// The method's parameters, in metres, degrees and pixels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Params {
    /// Minimum height difference of an obstacle pair, H_T (m).
    pub ht: f64,
    /// Maximum height difference considered, H_max (m).
    pub hmax: f64,
    /// Minimum slope θ_T (degrees).
    pub theta_deg: f64,
    /// Focal length f used to size windows (pixels).
    pub focal: f64,
}

/// The rows of the paper's Table I, and one for spinning LiDARs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// A Kinect-class depth camera indoors.
    Kinect,
    /// A stereo camera outdoors.
    Stereo,
    /// Chosen on the six KITTI scans (docs/lidar.md): H_T 0.15 m (a kerb,
    /// a low wall or a wheel; less is the street's own unevenness over tens
    /// of metres), H_max 0.6 m (an HDL-64's rings are 0.4° apart, 14 cm on
    /// a wall at 20 m: a pair then spans a few rings), θ_T 45°. The focal
    /// length is unused (scanners take the full definition only).
    Lidar,
}

impl std::str::FromStr for Preset {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "kinect" => Ok(Preset::Kinect),
            "stereo" => Ok(Preset::Stereo),
            "lidar" => Ok(Preset::Lidar),
            other => Err(Error::param("preset", format!("unknown preset {other:?} (kinect, stereo, lidar)"))),
        }
    }
}

impl Preset {
    /// The preset's parameters.
    pub fn params(self) -> Params {
        match self {
            Preset::Stereo => Params { ht: 0.27, hmax: 0.40, theta_deg: 45.0, focal: 630.0 },
            Preset::Kinect => Params { ht: 0.07, hmax: 0.20, theta_deg: 45.0, focal: 420.0 },
            Preset::Lidar => Params { ht: 0.15, hmax: 0.60, theta_deg: 45.0, focal: 420.0 },
        }
    }
}

/// The constants of the compatibility predicate, as the kernels see them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PredicateConsts {
    /// H_T, metres.
    pub ht: f32,
    /// H_max, metres.
    pub hmax: f32,
    /// sin²(θ_T).
    pub s2: f32,
}

/// Everything a backend needs, computed once in f64 and rounded to f32.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derived {
    /// The constants that size windows.
    pub window: WindowConsts,
    /// The constants of the predicate.
    pub predicate: PredicateConsts,
}

impl Params {
    /// Parameters checked against the domain of docs/method.md.
    pub fn new(ht: f64, hmax: f64, theta_deg: f64, focal: f64) -> Result<Self> {
        let p = Params { ht, hmax, theta_deg, focal };
        p.validate()?;
        Ok(p)
    }

    /// Checks every parameter's domain, naming the first one outside it.
    pub fn validate(&self) -> Result<()> {
        let finite = |name, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Error::param(name, format!("{v} is not a finite number")))
            }
        };
        finite("H_T", self.ht)?;
        finite("H_max", self.hmax)?;
        finite("theta_T", self.theta_deg)?;
        finite("focal", self.focal)?;
        if self.ht <= 0.0 {
            return Err(Error::param("H_T", format!("{} m must be > 0", self.ht)));
        }
        if self.hmax <= self.ht {
            return Err(Error::param("H_max", format!("{} m must exceed H_T = {} m", self.hmax, self.ht)));
        }
        if !(self.theta_deg > 0.0 && self.theta_deg < 90.0) {
            return Err(Error::param("theta_T", format!("{}° must lie strictly between 0 and 90", self.theta_deg)));
        }
        if self.focal <= 0.0 {
            return Err(Error::param("focal", format!("{} px must be > 0", self.focal)));
        }
        let d = self.derived();
        let w = d.window;
        for (name, c) in [("f·H_T", w.c_lo), ("f·H_max", w.c_hi), ("f·(H_max−H_T)", w.c_h), ("window width", w.c_w)]
        {
            if !(c.is_finite() && c > 0.0) {
                return Err(Error::param("focal", format!("{name} = {c} is not a positive f32")));
            }
        }
        if !(d.predicate.s2 > 0.0 && d.predicate.s2 < 1.0) {
            return Err(Error::param("theta_T", "sin²θ_T rounds outside (0, 1) in f32"));
        }
        Ok(())
    }

    /// The derived constants of docs/method.md ("Parameters").
    pub fn derived(&self) -> Derived {
        let f = self.focal;
        let theta = self.theta_deg.to_radians();
        let c_w = 2.0 * f * (std::f64::consts::FRAC_PI_2 - theta).tan() * self.hmax;
        Derived {
            window: WindowConsts {
                c_lo: (f * self.ht) as f32,
                c_hi: (f * self.hmax) as f32,
                c_h: (f * (self.hmax - self.ht)) as f32,
                c_w: c_w as f32,
                c_a: (c_w / 2.0) as f32,
            },
            predicate: PredicateConsts {
                ht: self.ht as f32,
                hmax: self.hmax as f32,
                s2: (theta.sin() * theta.sin()) as f32,
            },
        }
    }
}
