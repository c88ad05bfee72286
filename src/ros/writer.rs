//! `--out-bag OUT.mcap`: obsdet's results as a rosbag2 MCAP file (profile
//! `ros2`, CDR messages, `ros2msg` schemas embedded) that `ros2 bag`,
//! rviz, Foxglove and rosbags read. Written beside the target and renamed
//! over it when finished: a failed run leaves no partial bag.
use super::msgs::{self, Header, Image, LaserScan, PointCloud2, PointField};
use crate::error::{Error, Result};
use crate::io::atomic::Pending;
use crate::method::Mask;
use std::collections::BTreeMap;
use std::path::Path;

/// The mask, mono8 (255 where an obstacle).
pub const MASK_TOPIC: &str = "/obsdet/mask";
/// The obstacle points, PointCloud2.
pub const OBSTACLES_TOPIC: &str = "/obsdet/obstacles";
/// The ground points, PointCloud2.
pub const GROUND_TOPIC: &str = "/obsdet/ground";
/// The laser scan, LaserScan.
pub const SCAN_TOPIC: &str = "/obsdet/scan";

/// An output bag, written beside its target and renamed when finished.
pub struct OutBag {
    writer: mcap::Writer<Pending>,
    mask: u16,
    obstacles: u16,
    ground: u16,
    scan: u16,
    sequence: u32,
    path: std::path::PathBuf,
}

/// One frame's results, in the camera frame its `header.frame_id` names.
pub struct Results<'a> {
    /// The input message's stamp and frame, kept.
    pub header: &'a Header,
    /// The mask.
    pub mask: &'a Mask,
    /// x, y, z of the obstacle points, then of the ground points.
    pub obstacles: &'a [[f32; 3]],
    /// Valid points not marked.
    pub ground: &'a [[f32; 3]],
    /// The laser scan, when one was asked for.
    pub scan: Option<&'a LaserScan>,
}

impl OutBag {
    /// Starts a bag for `path` (refused when it exists).
    pub fn create(path: &Path) -> Result<Self> {
        let err = |e| mcap_error(path, e);
        let file = Pending::create(path)?;
        let options = mcap::WriteOptions::new().profile("ros2").library(concat!("obsdet ", env!("CARGO_PKG_VERSION")));
        let mut writer = options.create(file).map_err(err)?;
        let mut channel = |topic: &str, kind: &str| -> Result<u16> {
            let text = msgs::definition(kind).expect("obsdet writes types it defines");
            let schema = writer.add_schema(kind, "ros2msg", text.as_bytes()).map_err(err)?;
            writer.add_channel(schema, topic, "cdr", &BTreeMap::new()).map_err(err)
        };
        Ok(OutBag {
            mask: channel(MASK_TOPIC, msgs::IMAGE)?,
            obstacles: channel(OBSTACLES_TOPIC, msgs::POINT_CLOUD2)?,
            ground: channel(GROUND_TOPIC, msgs::POINT_CLOUD2)?,
            scan: channel(SCAN_TOPIC, msgs::LASER_SCAN)?,
            writer,
            sequence: 0,
            path: path.to_path_buf(),
        })
    }

    /// Writes a frame's messages, each logged at the frame's stamp.
    pub fn write(&mut self, r: &Results) -> Result<()> {
        let mono: Vec<u8> = r.mask.data.iter().map(|&m| if m != 0 { 255 } else { 0 }).collect(); // as --mask
        let mask = Image {
            header: r.header.clone(),
            height: r.mask.height,
            width: r.mask.width,
            encoding: "mono8".into(),
            is_bigendian: false,
            step: r.mask.width,
            data: &mono,
        };
        self.put(self.mask, r.header, &mask.encode())?;
        self.put(self.obstacles, r.header, &points(r.header, r.obstacles))?;
        self.put(self.ground, r.header, &points(r.header, r.ground))?;
        if let Some(scan) = r.scan {
            self.put(self.scan, r.header, &scan.encode())?;
        }
        Ok(())
    }

    fn put(&mut self, channel_id: u16, header: &Header, data: &[u8]) -> Result<()> {
        let time = header.stamp.nanos().max(0) as u64;
        self.sequence += 1;
        let h =
            mcap::records::MessageHeader { channel_id, sequence: self.sequence, log_time: time, publish_time: time };
        self.writer.write_to_known_channel(&h, data).map_err(|e| self.error(e))
    }

    fn error(&self, e: mcap::McapError) -> Error {
        mcap_error(&self.path, e)
    }

    /// Writes the summary and renames the bag into place.
    pub fn finish(mut self) -> Result<()> {
        self.writer.finish().map_err(|e| self.error(e))?;
        let OutBag { writer, .. } = self;
        writer.into_inner().commit()
    }
}

/// An MCAP error, its I/O cause named as such (a full disk says so).
fn mcap_error(path: &Path, e: mcap::McapError) -> Error {
    match e {
        mcap::McapError::Io(io) => Error::io(path, io),
        other => Error::format(path.display().to_string(), format!("MCAP: {other}")),
    }
}

/// An unorganized `PointCloud2` of float32 x, y, z (12 bytes a point).
fn points(header: &Header, xyz: &[[f32; 3]]) -> Vec<u8> {
    let data: &[u8] = bytemuck::cast_slice(xyz);
    let le: Vec<u8>;
    let data = if cfg!(target_endian = "little") {
        data
    } else {
        le = xyz.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        &le
    };
    let field = |name: &str, offset| PointField { name: name.into(), offset, datatype: msgs::FLOAT32, count: 1 };
    PointCloud2 {
        header: header.clone(),
        height: 1,
        width: xyz.len() as u32,
        fields: vec![field("x", 0), field("y", 4), field("z", 8)],
        is_bigendian: false,
        point_step: 12,
        row_step: 12 * xyz.len() as u32,
        data,
        is_dense: true,
    }
    .encode()
}
