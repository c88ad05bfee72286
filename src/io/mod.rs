//! Readers and writers, one file per format, and `load` which turns any
//! supported input file into a [`Frame`].
pub mod atomic;
pub mod camera;
pub mod depth;
pub mod lidar;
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
    /// The points, in camera axes.
    pub cloud: Cloud,
    /// The camera, when the input was an image (its fy is the default focal).
    pub camera: Option<Pinhole>,
    /// The sensor model and axes the input was read with.
    pub model: lidar::Model,
}

/// How to turn an image file into a cloud.
#[derive(Clone, Debug, Default)]
pub struct ImageOptions {
    /// Intrinsics from `--camera`, else the dataset's defaults.
    pub camera: Option<CameraFile>,
    /// Read a 16-bit image as KITTI disparity (value / 256 px), not depth.
    pub disparity: bool,
    /// `--sensor` and `--axes` for point inputs (PCD, KITTI `.bin`).
    pub lidar: lidar::Wanted,
}

/// Reads a PCD file, a 16-bit depth or disparity PNG, or a 16-bit or
/// float32 (metres) depth TIFF.
pub fn load(path: &Path, options: &ImageOptions) -> Result<Frame> {
    let (frame, _) = read(path, options, false)?;
    Ok(frame)
}

/// [`load`], with a warning when a 16-bit depth image's scale looks wrong
/// ([`depth::scale_warning`]: a pass over the depths, so a sequence asks
/// for it once).
pub fn load_checked(path: &Path, options: &ImageOptions) -> Result<(Frame, Option<String>)> {
    read(path, options, true)
}

fn read(path: &Path, options: &ImageOptions, check_scale: bool) -> Result<(Frame, Option<String>)> {
    let kind = extension_of(path);
    if kind == "pcd" || kind == "bin" {
        let (cloud, has_ring) = match kind.as_str() {
            "bin" => (lidar::read_kitti_bin(path)?, true),
            _ => pcd::read_with_fields(path).map(|(c, fields)| (c, fields.iter().any(|f| f == "ring")))?,
        };
        let model = lidar::decide(&cloud, has_ring, options.lidar);
        return Ok((Frame { cloud: lidar::apply(cloud, model), camera: None, model }, None));
    }
    if !matches!(kind.as_str(), "png" | "tif" | "tiff") {
        return Err(Error::format(
            path.display().to_string(),
            format!("unknown input type {kind:?}: expected .pcd, .bin (KITTI), .png, .tif or .tiff"),
        ));
    }
    let image = if kind == "png" { depth::Depth::Raw(png::read_u16(path)?) } else { tiff::read_depth(path)? };
    let camera = options.camera.as_ref().ok_or_else(|| {
        Error::Unsupported(format!(
            "{}: a depth image needs intrinsics: give --fx --fy --cx --cy or --camera FILE",
            path.display()
        ))
    })?;
    let pinhole = camera.pinhole()?;
    let scaled = check_scale && matches!(image, depth::Depth::Raw(_)) && !options.disparity;
    let (width, height, metres) = match image {
        depth::Depth::Metres { .. } if options.disparity => {
            return Err(Error::Unsupported(format!(
                "{}: a float32 TIFF holds depth in metres, not disparity: drop --disparity",
                path.display()
            )))
        }
        depth::Depth::Metres { width, height, data } => (width, height, data),
        depth::Depth::Raw(image) if options.disparity => {
            (image.width, image.height, depth::disparity_to_depth(&image, camera.fx, camera.baseline_or_err()?)?)
        }
        depth::Depth::Raw(image) => (image.width, image.height, depth::scale_depth(&image, camera.depth_scale)?),
    };
    if let Some([w, h]) = camera.size.filter(|&s| s != [width, height]) {
        return Err(Error::format(
            path.display().to_string(),
            format!("the image is {width}×{height}, its camera file is for {w}×{h} images"),
        ));
    }
    let warning = if scaled { depth::scale_warning(&metres) } else { None };
    let cloud = Cloud::from_depth(width, height, &metres, &pinhole)?;
    Ok((Frame { cloud, camera: Some(pinhole), model: lidar::Model::default() }, warning))
}

/// The file's extension in lower case (empty without one).
pub fn extension_of(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}
