//! Camera intrinsics from a small TOML or JSON file, the PCL OpenNI
//! grabber XML (`<depth><focal_length_x>…`), or the ROS calibration YAML
//! (`camera_info.yaml`: `image_width`, `image_height`, `camera_matrix`).
use crate::cloud::Pinhole;
use crate::error::{Error, Result};
use std::path::Path;

/// The depth unit most sensors use: millimetres.
pub const DEFAULT_DEPTH_SCALE: f64 = 1000.0;

/// Intrinsics and how raw image values become metres.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point column, pixels.
    pub cx: f64,
    /// Principal point row, pixels.
    pub cy: f64,
    /// Raw depth value per metre (1000 for mm, 5000 for TUM).
    #[serde(default = "default_scale")]
    pub depth_scale: f64,
    /// Stereo baseline in metres, for disparity images.
    #[serde(default)]
    pub baseline: Option<f64>,
    /// The image size the intrinsics are for ([width, height]), when the
    /// file says (ROS YAML): an image of another size is refused.
    #[serde(default)]
    pub size: Option<[u32; 2]>,
}

fn default_scale() -> f64 {
    DEFAULT_DEPTH_SCALE
}

impl CameraFile {
    /// The camera's intrinsics, checked.
    pub fn pinhole(&self) -> Result<Pinhole> {
        Pinhole::new(self.fx, self.fy, self.cx, self.cy)
    }

    /// The stereo baseline, metres, or an error naming the file that lacks it.
    pub fn baseline_or_err(&self) -> Result<f64> {
        self.baseline.ok_or_else(|| {
            Error::param("baseline", "a disparity image needs --baseline (metres) or baseline in the camera file")
        })
    }

    /// Reads `.toml`, `.json` or `.xml` (PCL grabber) by extension.
    pub fn read(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        Self::parse(&name, &super::extension_of(path), &super::read_file(path)?)
    }

    /// A camera file's content; `kind` is "toml", "json" or "xml", `name`
    /// for messages.
    pub fn parse(name: &str, kind: &str, bytes: &[u8]) -> Result<Self> {
        let text = std::str::from_utf8(bytes).map_err(|_| Error::format(name, "camera file is not UTF-8 text"))?;
        let bad = |m: String| Error::format(name, m);
        let camera = match kind {
            "toml" => toml::from_str::<CameraFile>(text).map_err(|e| bad(format!("camera TOML: {}", e.message())))?,
            "json" => serde_json::from_str::<CameraFile>(text).map_err(|e| bad(format!("camera JSON: {e}")))?,
            "xml" => parse_grabber_xml(text).map_err(|m| bad(format!("grabber XML: {m}")))?,
            "yaml" | "yml" => parse_ros_yaml(text).map_err(|m| bad(format!("ROS camera YAML: {m}")))?,
            other => {
                return Err(bad(format!("unknown camera file type {other:?}: expected .toml, .json, .xml or .yaml")))
            }
        };
        camera.pinhole()?;
        if !(camera.depth_scale.is_finite() && camera.depth_scale > 0.0) {
            return Err(Error::param("depth_scale", format!("{} in {name} must be > 0", camera.depth_scale)));
        }
        Ok(camera)
    }
}

/// The `<depth>` section of a PCL grabber intrinsics file (the whole
/// document when there is no `<depth>`), read with a real XML parser:
/// comments, CDATA and attributes are XML's, not text to search. PCL writes
/// `<rgb>` and `<depth>` side by side with no root element around them, so
/// the elements after the declaration are parsed inside one.
pub fn parse_grabber_xml(text: &str) -> std::result::Result<CameraFile, String> {
    let body = text.trim_start_matches('\u{feff}').trim_start();
    let body = match body.strip_prefix("<?xml") {
        Some(rest) => rest.split_once("?>").map(|(_, r)| r).ok_or("unterminated XML declaration")?,
        None => body,
    };
    let wrapped = format!("<obsdet-grabber>{body}</obsdet-grabber>");
    let doc = roxmltree::Document::parse(&wrapped).map_err(|e| format!("not well-formed XML: {e}"))?;
    let root = doc.root_element();
    let section = root.descendants().find(|n| n.has_tag_name("depth")).unwrap_or(root);
    let value = |tag: &str| -> std::result::Result<Option<f64>, String> {
        let Some(node) = section.descendants().find(|n| n.is_element() && n.has_tag_name(tag)) else {
            return Ok(None);
        };
        let raw: String = node.descendants().filter(|n| n.is_text()).filter_map(|n| n.text()).collect();
        raw.trim().parse::<f64>().map(Some).map_err(|_| format!("<{tag}> {:?} is not a number", raw.trim()))
    };
    let need = |tag: &str| value(tag)?.ok_or_else(|| format!("no <{tag}> element"));
    let depth_scale = match value("z_multiplication_factor")? {
        Some(m) if !(m.is_finite() && m > 0.0) => return Err(format!("z_multiplication_factor {m} must be > 0")),
        Some(m) => 1.0 / m,
        None => DEFAULT_DEPTH_SCALE,
    };
    Ok(CameraFile {
        fx: need("focal_length_x")?,
        fy: need("focal_length_y")?,
        cx: need("principal_point_x")?,
        cy: need("principal_point_y")?,
        depth_scale,
        baseline: None,
        size: None,
    })
}

/// A ROS camera calibration file (camera_calibration_parsers): the size
/// and K. The depth unit is not in it (millimetres unless a flag says).
pub fn parse_ros_yaml(text: &str) -> std::result::Result<CameraFile, String> {
    let docs = yaml_rust2::YamlLoader::load_from_str(text).map_err(|e| format!("not YAML: {e}"))?;
    let doc = docs.first().ok_or("empty")?;
    let size = |key: &str| -> std::result::Result<u32, String> {
        match doc[key].as_i64() {
            Some(v) if v > 0 && v <= u32::MAX as i64 => Ok(v as u32),
            Some(v) => Err(format!("{key} {v} must be > 0")),
            None => Err(format!("no {key}")),
        }
    };
    let (width, height) = (size("image_width")?, size("image_height")?);
    let data = doc["camera_matrix"]["data"].as_vec().ok_or("no camera_matrix.data")?;
    let k: Vec<f64> = data
        .iter()
        .map(|v| v.as_f64().or_else(|| v.as_i64().map(|i| i as f64)))
        .collect::<Option<_>>()
        .ok_or("camera_matrix.data holds something that is not a number")?;
    let k: [f64; 9] =
        k.try_into().map_err(|k: Vec<f64>| format!("camera_matrix.data has {} values, K needs 9", k.len()))?;
    Ok(CameraFile {
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
        depth_scale: DEFAULT_DEPTH_SCALE,
        baseline: None,
        size: Some([width, height]),
    })
}
