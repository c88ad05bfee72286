//! Camera files: the first byte picks TOML, JSON, the grabber XML or the
//! ROS camera YAML; a
//! camera read is always usable (positive focal lengths, positive scale).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&kind, text)) = data.split_first() else { return };
    let kind = ["toml", "json", "xml", "yaml"][kind as usize % 4];
    if let Ok(camera) = obsdet::io::CameraFile::parse("fuzz", kind, text) {
        assert!(camera.pinhole().is_ok() && camera.depth_scale > 0.0);
    }
});
