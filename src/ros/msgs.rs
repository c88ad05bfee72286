//! The ROS 2 messages obsdet reads and writes, decoded from and encoded to
//! CDR field by field in their `.msg` order (`sensor_msgs`, `std_msgs`,
//! `builtin_interfaces` of every ROS 2 release since Foxy).
use super::cdr::{Reader, Writer};
use crate::error::{Error, Result};

/// Its type name.
pub const IMAGE: &str = "sensor_msgs/msg/Image";
/// Its type name.
pub const CAMERA_INFO: &str = "sensor_msgs/msg/CameraInfo";
/// Its type name.
pub const POINT_CLOUD2: &str = "sensor_msgs/msg/PointCloud2";
/// Its type name.
pub const IMU: &str = "sensor_msgs/msg/Imu";
/// Its type name.
pub const LASER_SCAN: &str = "sensor_msgs/msg/LaserScan";

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, below 10⁹.
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds since the epoch.
    pub fn from_nanos(ns: i64) -> Self {
        Time { sec: ns.div_euclid(1_000_000_000) as i32, nanosec: ns.rem_euclid(1_000_000_000) as u32 }
    }
    /// As nanoseconds since the epoch.
    pub fn nanos(self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }
    /// Whether it is 0 (no stamp).
    pub fn is_zero(self) -> bool {
        self == Time::default()
    }
}

impl std::fmt::Display for Time {
    /// `sec.nanosec`, nine digits: a frame's name in a bag.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{:09}", self.sec, self.nanosec)
    }
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

impl Header {
    /// The header every stamped message begins with, alone.
    pub fn decode_prefix(bytes: &[u8], what: &'static str) -> Result<Header> {
        header(&mut Reader::new(bytes, what)?)
    }
}

fn header(r: &mut Reader) -> Result<Header> {
    let sec = r.i32("header.stamp.sec")?;
    let nanosec = r.u32("header.stamp.nanosec")?;
    Ok(Header { stamp: Time { sec, nanosec }, frame_id: r.string("header.frame_id")? })
}

fn write_header(w: &mut Writer, h: &Header) {
    w.i32(h.stamp.sec);
    w.u32(h.stamp.nanosec);
    w.string(&h.frame_id);
}

/// `sensor_msgs/Image`; `data` borrows the message.
#[derive(Clone, Debug, PartialEq)]
pub struct Image<'a> {
    /// Stamp and frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding, e.g. `16UC1`.
    pub encoding: String,
    /// Whether multi-byte values are big-endian.
    pub is_bigendian: bool,
    /// Bytes per row, padding included.
    pub step: u32,
    /// The pixels, `step` bytes a row.
    pub data: &'a [u8],
}

impl<'a> Image<'a> {
    /// Decodes a serialized message, borrowing its pixels.
    pub fn decode(bytes: &'a [u8]) -> Result<Self> {
        let r = &mut Reader::new(bytes, IMAGE)?;
        Ok(Image {
            header: header(r)?,
            height: r.u32("height")?,
            width: r.u32("width")?,
            encoding: r.string("encoding")?,
            is_bigendian: r.bool("is_bigendian")?,
            step: r.u32("step")?,
            data: r.bytes("data")?,
        })
    }

    /// Serializes it.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        write_header(&mut w, &self.header);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.encoding);
        w.u8(self.is_bigendian as u8);
        w.u32(self.step);
        w.bytes(self.data);
        w.finish()
    }

    /// Row `v`'s first `width × bytes` bytes, checked against `step` and
    /// the data's length.
    pub fn rows(&self, bytes: usize) -> Result<impl Iterator<Item = &'a [u8]> + '_> {
        let row = self.width as usize * bytes;
        let step = self.step as usize;
        let what = || format!("{IMAGE} {}", self.encoding);
        if step < row {
            return Err(Error::format(
                what(),
                format!("step {step} is less than width {} × {bytes} bytes", self.width),
            ));
        }
        let need = step * self.height.saturating_sub(1) as usize + row * (self.height > 0) as usize;
        if self.data.len() < need {
            return Err(Error::format(
                what(),
                format!("{} data bytes, {}×{} with step {step} needs {need}", self.data.len(), self.width, self.height),
            ));
        }
        Ok((0..self.height as usize).map(move |v| &self.data[v * step..v * step + row]))
    }
}

/// What obsdet takes of `sensor_msgs/CameraInfo`: the image size and K.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraInfo {
    /// Stamp and frame.
    pub header: Header,
    /// Rows of the calibrated image.
    pub height: u32,
    /// Columns of the calibrated image.
    pub width: u32,
    /// Row-major 3×3 intrinsics: fx 0 cx / 0 fy cy / 0 0 1.
    pub k: [f64; 9],
}

impl CameraInfo {
    /// Decodes a serialized message.
    pub fn decode(bytes: &[u8]) -> Result<Self> {
        let r = &mut Reader::new(bytes, CAMERA_INFO)?;
        let header = header(r)?;
        let height = r.u32("height")?;
        let width = r.u32("width")?;
        r.string("distortion_model")?;
        r.skip_f64s("d")?;
        Ok(CameraInfo { header, height, width, k: r.f64s::<9>("k")? })
    }
}

/// `sensor_msgs/PointField`.
#[derive(Clone, Debug, PartialEq)]
pub struct PointField {
    /// The field's name, e.g. `x`.
    pub name: String,
    /// Its byte offset in a point.
    pub offset: u32,
    /// 7 = FLOAT32 (1 INT8 … 8 FLOAT64).
    pub datatype: u8,
    /// Elements.
    pub count: u32,
}

/// The `datatype` of a float32 field.
pub const FLOAT32: u8 = 7;

/// `sensor_msgs/PointCloud2`; `data` borrows the message.
#[derive(Clone, Debug, PartialEq)]
pub struct PointCloud2<'a> {
    /// Stamp and frame.
    pub header: Header,
    /// Rows (1 when unorganized).
    pub height: u32,
    /// Points a row.
    pub width: u32,
    /// The fields of a point.
    pub fields: Vec<PointField>,
    /// Whether multi-byte values are big-endian.
    pub is_bigendian: bool,
    /// Bytes a point.
    pub point_step: u32,
    /// Bytes a row.
    pub row_step: u32,
    /// The points.
    pub data: &'a [u8],
    /// Whether every point is finite.
    pub is_dense: bool,
}

impl<'a> PointCloud2<'a> {
    /// Decodes a serialized message, borrowing its points.
    pub fn decode(bytes: &'a [u8]) -> Result<Self> {
        let r = &mut Reader::new(bytes, POINT_CLOUD2)?;
        let header = header(r)?;
        let height = r.u32("height")?;
        let width = r.u32("width")?;
        let n = r.count(9, "fields")?;
        let mut fields = Vec::with_capacity(n);
        for _ in 0..n {
            fields.push(PointField {
                name: r.string("fields.name")?,
                offset: r.u32("fields.offset")?,
                datatype: r.u8("fields.datatype")?,
                count: r.u32("fields.count")?,
            });
        }
        Ok(PointCloud2 {
            header,
            height,
            width,
            fields,
            is_bigendian: r.bool("is_bigendian")?,
            point_step: r.u32("point_step")?,
            row_step: r.u32("row_step")?,
            data: r.bytes("data")?,
            is_dense: r.bool("is_dense")?,
        })
    }

    /// Serializes it.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        write_header(&mut w, &self.header);
        w.u32(self.height);
        w.u32(self.width);
        w.u32(self.fields.len() as u32);
        for f in &self.fields {
            w.string(&f.name);
            w.u32(f.offset);
            w.u8(f.datatype);
            w.u32(f.count);
        }
        w.u8(self.is_bigendian as u8);
        w.u32(self.point_step);
        w.u32(self.row_step);
        w.bytes(self.data);
        w.u8(self.is_dense as u8);
        w.finish()
    }
}

/// What obsdet takes of `sensor_msgs/Imu`: the accelerometer.
#[derive(Clone, Debug, PartialEq)]
pub struct Imu {
    /// Stamp and frame.
    pub header: Header,
    /// m/s², in the IMU's frame; at rest it points up (opposite gravity).
    pub linear_acceleration: [f64; 3],
}

impl Imu {
    /// Decodes a serialized message.
    pub fn decode(bytes: &[u8]) -> Result<Self> {
        let r = &mut Reader::new(bytes, IMU)?;
        let header = header(r)?;
        r.f64s::<4>("orientation")?;
        r.f64s::<9>("orientation_covariance")?;
        r.f64s::<3>("angular_velocity")?;
        r.f64s::<9>("angular_velocity_covariance")?;
        Ok(Imu { header, linear_acceleration: r.f64s::<3>("linear_acceleration")? })
    }
}

/// `sensor_msgs/LaserScan`, written by obsdet.
#[derive(Clone, Debug, PartialEq)]
pub struct LaserScan {
    /// Stamp and frame.
    pub header: Header,
    /// First bin's angle, radians.
    pub angle_min: f32,
    /// Last bin's angle, radians.
    pub angle_max: f32,
    /// Angle between bins, radians.
    pub angle_increment: f32,
    /// Nearest range, metres.
    pub range_min: f32,
    /// Farthest range, metres.
    pub range_max: f32,
    /// A range a bin, +inf where nothing.
    pub ranges: Vec<f32>,
}

impl LaserScan {
    /// Serializes it.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        write_header(&mut w, &self.header);
        for v in [self.angle_min, self.angle_max, self.angle_increment, 0.0, 0.0, self.range_min, self.range_max] {
            w.f32(v); // time_increment and scan_time 0: one image, no sweep
        }
        w.f32s(&self.ranges);
        w.f32s(&[]);
        w.finish()
    }
}

/// The `ros2msg` definitions MCAP schemas carry (the type first, then
/// each type it uses after a line of 80 `=` and `MSG: name`), as rosbag2
/// writes them.
pub fn definition(kind: &str) -> Option<String> {
    const TIME: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
    const HEADER: &str = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
    const FIELD: &str = "MSG: sensor_msgs/PointField\nuint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\n\
uint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n";
    let (body, uses): (&str, &[&str]) = match kind {
        IMAGE => (
            "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n",
            &[HEADER, TIME],
        ),
        POINT_CLOUD2 => (
            "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\nbool is_bigendian\n\
uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
            &[HEADER, TIME, FIELD],
        ),
        LASER_SCAN => (
            "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n\
float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\nfloat32[] ranges\nfloat32[] intensities\n",
            &[HEADER, TIME],
        ),
        _ => return None,
    };
    let rule = "=".repeat(80);
    Some(uses.iter().fold(body.to_string(), |text, u| format!("{text}{rule}\n{u}")))
}
