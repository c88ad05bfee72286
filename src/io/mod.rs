//! Readers and writers, one file per format, and `load` which turns any
//! supported input file into a [`Frame`].
pub mod atomic;
pub mod camera;
pub mod depth;
pub mod lzf;
pub mod map;
pub mod orientations;
pub mod pcd;
pub mod png;
pub mod report;
pub mod tiff;

use crate::cloud::{Cloud, Pinhole};
use crate::error::{Error, Result};
use std::path::Path;

pub use camera::CameraFile;

/// The largest decoded image obsdet allocates (a 16-bit 16384×16384 depth
/// image): a header claiming more is refused before allocation.
pub const MAX_IMAGE_BYTES: usize = 512 << 20;

/// An input as the detector sees it, with what the writers need beside it.
#[derive(Clone, Debug)]
pub struct Frame {
    pub cloud: Cloud,
    /// The camera, when the input was an image (its fy is the default focal).
    pub camera: Option<Pinhole>,
}

/// How to turn an image file into a cloud.
#[derive(Clone, Debug, Default)]
pub struct ImageOptions {
    pub camera: Option<CameraFile>,
    /// Read a 16-bit image as KITTI disparity (value / 256 px), not depth.
    pub disparity: bool,
}

/// Reads a PCD file, a 16-bit depth or disparity PNG, or a 16-bit TIFF.
pub fn load(path: &Path, options: &ImageOptions) -> Result<Frame> {
    match extension_of(path).as_str() {
        "pcd" => Ok(Frame { cloud: pcd::read(path)?, camera: None }),
        "png" | "tif" | "tiff" => {
            let image = if extension_of(path) == "png" { png::read_u16(path)? } else { tiff::read_u16(path)? };
            let camera = options.camera.as_ref().ok_or_else(|| {
                Error::Unsupported(format!(
                    "{}: a depth image needs intrinsics: give --fx --fy --cx --cy or --camera FILE",
                    path.display()
                ))
            })?;
            let pinhole = camera.pinhole()?;
            let metres = if options.disparity {
                depth::disparity_to_depth(&image, camera.fx, camera.baseline_or_err()?)?
            } else {
                depth::scale_depth(&image, camera.depth_scale)?
            };
            let cloud = Cloud::from_depth(image.width, image.height, &metres, &pinhole)?;
            Ok(Frame { cloud, camera: Some(pinhole) })
        }
        other => Err(Error::format(
            path.display().to_string(),
            format!("unknown input type {other:?}: expected .pcd, .png, .tif or .tiff"),
        )),
    }
}

pub fn extension_of(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}
