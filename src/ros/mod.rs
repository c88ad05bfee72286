//! ROS 2 without a ROS install: rosbag2 recordings in (MCAP, sqlite3, bag
//! folders) and out (MCAP), the messages they carry decoded from CDR.
//!
//! - [`bag::Bag`]: topics and raw messages of a recording;
//! - [`frames::FrameTopic`]: a depth image or cloud topic as obsdet frames,
//!   with the camera info and the IMU reading of each;
//! - [`writer::OutBag`]: mask, obstacle and ground clouds, laser scan.
pub mod bag;
pub mod cdr;
pub mod frames;
pub mod msgs;
pub mod writer;

pub use bag::{is_bag, Bag, Topic};
pub use frames::{BagFrame, FrameTopic, Topics};
pub use writer::OutBag;
