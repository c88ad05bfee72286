//! detect's ROS 2 side: which topics of a bag to read (`--topic`,
//! `--camera-info-topic`, `--imu-topic`, `--imu-tolerance`) and the bag
//! it writes (`--out-bag`).
use clap::Args;
use obsdet::ros::{self, msgs, Bag, FrameTopic};
use obsdet::{Detection, Result};
use std::path::PathBuf;

#[derive(Args, Debug, Clone, Default)]
pub struct BagArgs {
    /// A bag's depth image (sensor_msgs/Image 16UC1 or 32FC1) or organized
    /// cloud (sensor_msgs/PointCloud2) topic; default: its only one.
    #[arg(long, value_name = "TOPIC")]
    pub topic: Option<String>,
    /// The images' sensor_msgs/CameraInfo topic; default: camera_info
    /// beside the image topic. --camera or --fx… override it.
    #[arg(long, value_name = "TOPIC")]
    pub camera_info_topic: Option<String>,
    /// A sensor_msgs/Imu topic whose linear_acceleration at rest, in the
    /// depth camera's optical axes, gives each frame's down vector.
    #[arg(long, value_name = "TOPIC")]
    pub imu_topic: Option<String>,
    /// How far an IMU message's stamp may be from a frame's, milliseconds;
    /// a frame with none that close keeps the previous orientation.
    #[arg(long, value_name = "MS", default_value_t = 50.0, allow_negative_numbers = true)]
    pub imu_tolerance: f64,
    /// Write the results as a rosbag2 MCAP file: /obsdet/mask (Image mono8,
    /// 255 = obstacle), /obsdet/obstacles and /obsdet/ground (PointCloud2),
    /// /obsdet/scan (LaserScan), each with the frame's stamp and frame_id.
    #[arg(long, value_name = "OUT.mcap")]
    pub out_bag: Option<PathBuf>,
}

impl BagArgs {
    pub fn topics(&self) -> ros::Topics {
        ros::Topics {
            frames: self.topic.clone(),
            camera_info: self.camera_info_topic.clone(),
            imu: self.imu_topic.clone(),
        }
    }

    /// The flags that only mean something for a bag input, given.
    pub fn bag_only_flags(&self) -> Vec<&'static str> {
        [
            ("--topic", self.topic.is_some()),
            ("--camera-info-topic", self.camera_info_topic.is_some()),
            ("--imu-topic", self.imu_topic.is_some()),
        ]
        .into_iter()
        .filter(|f| f.1)
        .map(|f| f.0)
        .collect()
    }

    pub fn tolerance_ns(&self) -> Result<i64> {
        let ms = self.imu_tolerance;
        if !(ms.is_finite() && ms >= 0.0) {
            return Err(obsdet::Error::param("imu-tolerance", format!("{ms} ms must be a finite number ≥ 0")));
        }
        Ok((ms * 1e6).round() as i64)
    }
}

/// One line per topic: `obsdet info BAG`.
pub fn describe(bag: &Bag) -> Vec<String> {
    let width = bag.topics().iter().map(|t| t.name.len()).max().unwrap_or(0);
    bag.topics().iter().map(|t| format!("{:width$}  {}  {} messages", t.name, t.kind, t.count)).collect()
}

/// The opening line of a bag's run: what is read and how.
pub fn summary(t: &FrameTopic, frames: usize) -> String {
    let mut line = format!("{}: {} frames of {} ({})", t.bag_path().display(), frames, t.topic.name, t.topic.kind);
    if let Some(c) = &t.camera_info_topic {
        line += &format!(", camera from {c}");
    }
    if let Some(i) = &t.imu_topic {
        line += &format!(", down vector from {i}");
    }
    let unused = t.unused_imu_topics();
    if !unused.is_empty() {
        line += &format!("; the bag has {} (--imu-topic reads it)", unused.join(", "));
    }
    line
}

/// A detection's scan as a LaserScan message.
pub fn laser_scan(header: &msgs::Header, scan: &obsdet::obstacles::Scan) -> msgs::LaserScan {
    msgs::LaserScan {
        header: header.clone(),
        angle_min: scan.angle_min as f32,
        angle_max: scan.angle_max as f32,
        angle_increment: scan.angle_increment as f32,
        range_min: scan.range_min as f32,
        range_max: scan.range_max as f32,
        ranges: scan.ranges.clone(),
    }
}

/// The obstacle and the ground points of a detection, camera frame.
pub fn split(cloud: &obsdet::Cloud, d: &Detection) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let (mut obstacles, mut ground) = (vec![], vec![]);
    for i in 0..cloud.len() {
        if d.mask.data[i] != 0 {
            obstacles.push(cloud.point(i));
        } else if cloud.is_valid(i) {
            ground.push(cloud.point(i));
        }
    }
    (obstacles, ground)
}
