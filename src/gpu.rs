//! The detector's view of the Vulkan engine: `vk::Engine` with the
//! `vulkan` feature; without it, types that cannot be made (an engine is
//! never opened, and a vk backend fails to build with an error saying so),
//! so the detector has one code path either way.
#[cfg(feature = "vulkan")]
pub use crate::vk::{Engine, Options, Ticket};

#[cfg(not(feature = "vulkan"))]
pub use none::{Engine, Options, Ticket};

#[cfg(not(feature = "vulkan"))]
mod none {
    use crate::backend::Kernel;
    use crate::cloud::Cloud;
    use crate::error::{Error, Result};
    use crate::method::Mask;
    use crate::params::Derived;
    use crate::stages::StageTimes;

    /// No Vulkan engine exists in a build without the `vulkan` feature.
    pub enum Engine {}

    /// A frame in flight on an engine that cannot exist.
    #[derive(Debug)]
    pub enum Ticket {}

    /// Nothing to choose without Vulkan.
    #[derive(Clone, Debug, Default)]
    pub struct Options;

    impl Options {
        /// No environment to read.
        pub fn from_env() -> Result<Self> {
            Ok(Options)
        }
    }

    impl Engine {
        /// Always the error that names the missing feature.
        pub fn new(_: &Options) -> Result<Self> {
            Err(Error::Backend(
                "this obsdet was built without the `vulkan` feature: no vk backend (use a cpu backend)".into(),
            ))
        }

        /// Unreachable: no engine exists.
        pub fn slots(&self) -> usize {
            match *self {}
        }

        /// Unreachable: no engine exists.
        pub fn run(
            &mut self,
            _: Kernel,
            _: &Cloud,
            _: Option<&Cloud>,
            _: &Derived,
        ) -> Result<(Mask, Option<StageTimes>)> {
            match *self {}
        }

        /// Unreachable: no engine exists.
        pub fn submit(&mut self, _: Kernel, _: &Cloud, _: Option<&Cloud>, _: &Derived) -> Result<Ticket> {
            match *self {}
        }

        /// Unreachable: no engine exists.
        pub fn wait(&mut self, ticket: Ticket) -> Result<(Mask, Option<StageTimes>)> {
            match ticket {}
        }
    }
}
