//! A bag's depth images or organized clouds as obsdet frames, each with
//! its stamp, `frame_id` and the IMU reading nearest it.
use super::bag::{Bag, Topic};
use super::msgs::{self, CameraInfo, Header, Image, Imu, PointCloud2, Time};
use crate::cloud::{Cloud, Pinhole};
use crate::error::{Error, Result};
use crate::io::{self, CameraFile};

/// The topics to read: `None` picks what the bag makes unambiguous.
#[derive(Clone, Debug, Default)]
pub struct Topics {
    /// The depth image or cloud topic; default: the bag's only one.
    pub frames: Option<String>,
    /// Default: `camera_info` beside the image topic, when the bag has it.
    pub camera_info: Option<String>,
    /// The accelerometer; default: none.
    pub imu: Option<String>,
}

/// One frame of a bag.
pub struct BagFrame {
    /// The message's stamp.
    pub stamp: Time,
    /// The message's frame_id.
    pub frame_id: String,
    /// The frame as obsdet reads it.
    pub frame: io::Frame,
    /// The IMU's acceleration nearest the stamp within the tolerance.
    pub accel: Option<[f64; 3]>,
}

/// The frames of one topic of a bag, with what describes them.
pub struct FrameTopic<'b> {
    bag: &'b Bag,
    /// The image or cloud topic.
    pub topic: Topic,
    /// The camera info topic, if any.
    pub camera_info_topic: Option<String>,
    /// Its first message.
    pub camera_info: Option<CameraInfo>,
    /// The IMU topic, if any.
    pub imu_topic: Option<String>,
    imu: Vec<(i64, [f64; 3])>,
}

fn is_frame_type(kind: &str) -> bool {
    kind == msgs::IMAGE || kind == msgs::POINT_CLOUD2
}

impl<'b> FrameTopic<'b> {
    /// Chooses the topics, reads the camera info and the IMU track.
    pub fn open(bag: &'b Bag, want: &Topics) -> Result<Self> {
        let name = bag.path().display().to_string();
        let topic = match &want.frames {
            Some(t) => {
                let found = bag.topic(t).ok_or_else(|| {
                    Error::format(&name, format!("no topic {t}; the bag has {}", list(bag.topics().iter())))
                })?;
                if !is_frame_type(&found.kind) {
                    return Err(Error::format(
                        &name,
                        format!(
                            "--topic {t} is {}: obsdet reads {} or {}",
                            found.kind,
                            msgs::IMAGE,
                            msgs::POINT_CLOUD2
                        ),
                    ));
                }
                found.clone()
            }
            None => {
                let frames: Vec<&Topic> = bag.topics().iter().filter(|t| is_frame_type(&t.kind)).collect();
                match frames.as_slice() {
                    [one] => (*one).clone(),
                    [] => {
                        return Err(Error::format(
                            &name,
                            format!("no Image or PointCloud2 topic; the bag has {}", list(bag.topics().iter())),
                        ))
                    }
                    many => {
                        return Err(Error::format(
                            &name,
                            format!(
                                "{} image or cloud topics ({}): choose one with --topic",
                                many.len(),
                                list(many.iter().copied())
                            ),
                        ))
                    }
                }
            }
        };
        let camera_info_topic = match &want.camera_info {
            Some(t) => Some(checked(bag, &name, t, msgs::CAMERA_INFO, "--camera-info-topic")?),
            None if topic.kind == msgs::IMAGE => {
                let beside = match topic.name.rsplit_once('/') {
                    Some((dir, _)) => format!("{dir}/camera_info"),
                    None => "camera_info".into(),
                };
                bag.topic(&beside).filter(|t| t.kind == msgs::CAMERA_INFO).map(|t| t.name.clone())
            }
            None => None,
        };
        let imu_topic = want.imu.as_ref().map(|t| checked(bag, &name, t, msgs::IMU, "--imu-topic")).transpose()?;
        let mut camera_info = None;
        let mut imu = vec![];
        let side: Vec<&str> = camera_info_topic.iter().chain(imu_topic.iter()).map(String::as_str).collect();
        if !side.is_empty() {
            bag.read(&side, |t, _, data| {
                if Some(t) == camera_info_topic.as_deref() {
                    if camera_info.is_none() {
                        camera_info = Some(CameraInfo::decode(data)?);
                    }
                } else {
                    let m = Imu::decode(data)?;
                    imu.push((m.header.stamp.nanos(), m.linear_acceleration));
                }
                Ok(())
            })?;
        }
        imu.sort_by_key(|m| m.0);
        Ok(FrameTopic { bag, topic, camera_info_topic, camera_info, imu_topic, imu })
    }

    /// The bag the frames come from.
    pub fn bag_path(&self) -> &std::path::Path {
        self.bag.path()
    }

    /// The Imu topics the bag has beside the one chosen (for a hint).
    pub fn unused_imu_topics(&self) -> Vec<String> {
        let chosen = self.imu_topic.as_deref();
        self.bag
            .topics()
            .iter()
            .filter(|t| t.kind == msgs::IMU && Some(t.name.as_str()) != chosen)
            .map(|t| t.name.clone())
            .collect()
    }

    /// The camera of the images: `camera` (flags or file) when given, else
    /// the bag's camera info; clouds need none.
    pub fn camera(&self, camera: Option<&CameraFile>) -> Result<Option<Pinhole>> {
        if self.topic.kind != msgs::IMAGE {
            return Ok(None);
        }
        if let Some(c) = camera {
            return c.pinhole().map(Some);
        }
        let info = self.camera_info.as_ref().ok_or_else(|| {
            Error::Unsupported(format!(
                "{}: no camera_info topic beside {}: give --camera-info-topic, --camera FILE or --fx --fy --cx --cy",
                self.bag.path().display(),
                self.topic.name
            ))
        })?;
        let k = info.k;
        Pinhole::new(k[0], k[4], k[2], k[5]).map(Some)
    }

    /// The stamp of every frame, in order (headers only: the outputs'
    /// `{stem}`s are checked before any work).
    pub fn stamps(&self) -> Result<Vec<Time>> {
        let what = if self.topic.kind == msgs::IMAGE { msgs::IMAGE } else { msgs::POINT_CLOUD2 };
        let mut out = vec![];
        self.bag.read(&[&self.topic.name], |_, log_time, data| {
            out.push(stamp_of(&Header::decode_prefix(data, what)?, log_time));
            Ok(())
        })?;
        Ok(out)
    }

    /// Calls `each` for every frame in the order recorded. `depth_scale`
    /// (raw units per metre) applies to 16-bit images; `tolerance_ns`
    /// bounds how far the IMU reading may be from a frame's stamp.
    /// A cloud's sensor model and axes follow `lidar` (`--sensor`,
    /// `--axes`), else its fields (a `ring` says LiDAR) and points.
    pub fn frames(
        &self,
        camera: Option<&CameraFile>,
        depth_scale: f64,
        tolerance_ns: i64,
        lidar: io::lidar::Wanted,
        mut each: impl FnMut(BagFrame) -> Result<()>,
    ) -> Result<()> {
        let pinhole = self.camera(camera)?;
        let info_size = self.camera_info.as_ref().filter(|_| camera.is_none()).map(|i| (i.width, i.height));
        let is_image = self.topic.kind == msgs::IMAGE;
        let name = format!("{} {}", self.bag.path().display(), self.topic.name);
        self.bag.read(&[&self.topic.name], |_, log_time, data| {
            let (header, frame) = if is_image {
                let image = Image::decode(data)?;
                if let Some(size) = info_size.filter(|&s| s != (image.width, image.height) && s != (0, 0)) {
                    return Err(Error::format(
                        &name,
                        format!("an image is {}×{}, the camera info {}×{}", image.width, image.height, size.0, size.1),
                    ));
                }
                let pinhole = pinhole.as_ref().expect("images have a camera");
                let frame = depth_frame(&image, pinhole, depth_scale)?;
                (image.header, frame)
            } else {
                let message = PointCloud2::decode(data)?;
                let has_ring = message.fields.iter().any(|f| f.name == "ring");
                let cloud = cloud_frame(&message)?;
                let model = io::lidar::decide(&cloud, has_ring, lidar);
                let frame = io::Frame { cloud: io::lidar::apply(cloud, model), camera: None, model };
                (message.header, frame)
            };
            let stamp = stamp_of(&header, log_time);
            let accel = nearest(&self.imu, stamp.nanos(), tolerance_ns);
            each(BagFrame { stamp, frame_id: header.frame_id, frame, accel })
        })
    }
}

/// A header's stamp, or the time it was logged when the stamp is zero.
fn stamp_of(header: &Header, log_time: u64) -> Time {
    if header.stamp.is_zero() {
        Time::from_nanos(log_time as i64)
    } else {
        header.stamp
    }
}

fn checked(bag: &Bag, name: &str, topic: &str, kind: &str, flag: &str) -> Result<String> {
    match bag.topic(topic) {
        Some(t) if t.kind == kind => Ok(t.name.clone()),
        Some(t) => Err(Error::format(name, format!("{flag} {topic} is {}, not {kind}", t.kind))),
        None => {
            Err(Error::format(name, format!("{flag}: no topic {topic}; the bag has {}", list(bag.topics().iter()))))
        }
    }
}

fn list<'a>(topics: impl Iterator<Item = &'a Topic>) -> String {
    let all: Vec<String> = topics.map(|t| format!("{} ({})", t.name, t.kind)).collect();
    if all.is_empty() {
        "no topics".into()
    } else {
        all.join(", ")
    }
}

/// The reading nearest `t` within `tolerance`, from a track sorted by time.
fn nearest(track: &[(i64, [f64; 3])], t: i64, tolerance: i64) -> Option<[f64; 3]> {
    let i = track.partition_point(|m| m.0 < t);
    [i.checked_sub(1), Some(i)]
        .into_iter()
        .flatten()
        .filter_map(|j| track.get(j))
        .filter(|m| (m.0 - t).abs() <= tolerance)
        .min_by_key(|m| (m.0 - t).abs())
        .map(|m| m.1)
}

/// A depth image in metres: `16UC1`/`mono16` raw units over `depth_scale`
/// (0 = none), `32FC1` metres as they are (REP 118: NaN, ±inf, 0 = none).
pub fn depth_frame(image: &Image, camera: &Pinhole, depth_scale: f64) -> Result<io::Frame> {
    // Before any row is visited: a 0-wide image of a billion rows is empty.
    crate::cloud::pixel_count(image.width, image.height)
        .map_err(|e| Error::format(format!("{} {}", msgs::IMAGE, image.encoding), e.to_string()))?;
    let big = image.is_bigendian;
    let mut metres = Vec::with_capacity(image.width as usize * image.height as usize);
    match image.encoding.as_str() {
        "16UC1" | "mono16" => {
            io::depth::check_scale(depth_scale)?;
            for row in image.rows(2)? {
                metres.extend(row.chunks_exact(2).map(|b| {
                    let raw = if big { u16::from_be_bytes([b[0], b[1]]) } else { u16::from_le_bytes([b[0], b[1]]) };
                    io::depth::metres(raw, depth_scale)
                }));
            }
        }
        "32FC1" => {
            for row in image.rows(4)? {
                metres.extend(row.chunks_exact(4).map(|b| {
                    let b = [b[0], b[1], b[2], b[3]];
                    if big {
                        f32::from_be_bytes(b)
                    } else {
                        f32::from_le_bytes(b)
                    }
                }));
            }
        }
        other => {
            return Err(Error::Unsupported(format!(
                "{} encoding {other:?}: obsdet reads depth as 16UC1 (millimetres) or 32FC1 (metres)",
                msgs::IMAGE
            )))
        }
    }
    let cloud = Cloud::from_depth(image.width, image.height, &metres, camera)?;
    Ok(io::Frame { cloud, camera: Some(*camera), model: Default::default() })
}

/// float32 x, y, z of a `PointCloud2` at their offsets, as the message
/// holds them (the axes are applied after). Organized when `height > 1`.
pub fn cloud_frame(c: &PointCloud2) -> Result<Cloud> {
    let what = || format!("{} {}×{}", msgs::POINT_CLOUD2, c.width, c.height);
    let field = |axis: &str| -> Result<usize> {
        let f = c
            .fields
            .iter()
            .find(|f| f.name == axis)
            .ok_or_else(|| Error::format(what(), format!("no {axis} field")))?;
        if f.datatype != msgs::FLOAT32 || f.count != 1 {
            return Err(Error::format(
                what(),
                format!("field {axis} is datatype {} × {}: obsdet reads float32 (7) × 1", f.datatype, f.count),
            ));
        }
        if f.offset as u64 + 4 > c.point_step as u64 {
            return Err(Error::format(
                what(),
                format!("field {axis} at offset {} overruns point_step {}", f.offset, c.point_step),
            ));
        }
        Ok(f.offset as usize)
    };
    let offsets = [field("x")?, field("y")?, field("z")?];
    crate::cloud::pixel_count(c.width, c.height).map_err(|e| Error::format(what(), e.to_string()))?;
    let (w, h, step, row) = (c.width as usize, c.height as usize, c.point_step as usize, c.row_step as usize);
    if w.checked_mul(step).is_none_or(|b| b > row) {
        return Err(Error::format(what(), format!("row_step {row} is less than width × point_step {step}")));
    }
    let need = row.checked_mul(h.saturating_sub(1)).and_then(|b| b.checked_add(if h > 0 { w * step } else { 0 }));
    if need.is_none_or(|n| n > c.data.len()) {
        return Err(Error::format(
            what(),
            format!("{} data bytes, too few for row_step {row} × height {h}", c.data.len()),
        ));
    }
    let n = c.width as usize * c.height as usize;
    let mut xyz = [Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n)];
    for v in 0..h {
        for u in 0..w {
            let at = v * row + u * step;
            for (axis, &o) in xyz.iter_mut().zip(&offsets) {
                let b: [u8; 4] = c.data[at + o..at + o + 4].try_into().expect("4 bytes");
                axis.push(if c.is_bigendian { f32::from_be_bytes(b) } else { f32::from_le_bytes(b) });
            }
        }
    }
    let [x, y, z] = xyz;
    let cloud = Cloud::new(c.width, c.height, x, y, z)?;
    Ok(if c.height > 1 { cloud } else { cloud.into_unorganized() })
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_nearest_reading_within_the_tolerance() {
        let track = [(100, [1.0; 3]), (200, [2.0; 3]), (400, [4.0; 3])];
        assert_eq!(super::nearest(&track, 160, 50), Some([2.0; 3]));
        assert_eq!(super::nearest(&track, 140, 50), Some([1.0; 3]));
        assert_eq!(super::nearest(&track, 300, 50), None);
        assert_eq!(super::nearest(&track, 1000, 600), Some([4.0; 3]));
        assert_eq!(super::nearest(&[], 0, 10), None);
    }
}
