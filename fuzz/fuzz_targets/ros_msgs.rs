//! The CDR decoders of obsdet::ros and the frame conversions after them:
//! any bytes give a message or an error; a decoded image or cloud becomes
//! a frame or an error, never a panic.
#![no_main]
use obsdet::ros::{frames, msgs};
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let camera = obsdet::Pinhole::new(500.0, 500.0, 2.0, 2.0).unwrap();
    if let Ok(image) = msgs::Image::decode(data) {
        if (image.width as u64) * (image.height as u64) <= 1 << 20 {
            let _ = frames::depth_frame(&image, &camera, 1000.0);
        }
    }
    if let Ok(cloud) = msgs::PointCloud2::decode(data) {
        if (cloud.width as u64) * (cloud.height as u64) <= 1 << 20 {
            let _ = frames::cloud_frame(&cloud);
        }
    }
    let _ = msgs::CameraInfo::decode(data);
    let _ = msgs::Imu::decode(data);
});
