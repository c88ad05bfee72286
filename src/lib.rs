//! obsdet: obstacle detection on range images after Talukder et al. (2002)
//! and Mendes, Osório and Wolf (Robotica, 2015), exact on every backend.
//!
//! Data flows one way: a reader (`io`) gives a [`Cloud`], a [`Detector`]
//! (backend chosen once) gives a [`Mask`] with timings, writers save it.
#![deny(missing_docs)]
pub mod backend;
pub mod capi;
pub(crate) mod chunks;
pub mod cloud;
pub mod cpu;
pub mod detector;
pub mod error;
pub mod gpu;
pub mod io;
pub mod level;
pub mod method;
pub mod obstacles;
pub mod params;
pub mod render;
pub mod rng;
#[cfg(feature = "ros")]
pub mod ros;
pub mod sensor;
pub mod stages;
#[cfg(test)]
mod test_rng;
mod threshold;
#[cfg(feature = "vulkan")]
pub mod vk;
pub mod window;

#[cfg(feature = "vulkan")]
pub mod shaders {
    //! SPIR-V words of `glsl/*.comp`, compiled by build.rs.
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}

pub use backend::Backend;
pub use cloud::{Cloud, Pinhole};
pub use detector::{Detection, Detector, Pipelined};
pub use error::{Error, Result};
pub use level::{Down, Level};
pub use method::Mask;
pub use params::{Params, Preset};
pub use sensor::{Points, Sensor};
pub use window::WindowPolicy;
