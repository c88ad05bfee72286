//! Vulkan faults during a run (injected: `obsdet::vk::Faults`, the same
//! errors a driver returns, through the same code): out of device memory
//! and a lost device come back as errors naming them, never a panic or a
//! partial mask; after an out-of-memory the detector still works, after a
//! device loss it refuses to run, and neither leaks an object.
#![cfg(feature = "vulkan")]
mod common;
use obsdet::vk::{Faults, Options};
use obsdet::{Backend, Detector, Error, Preset};

fn detector(faults: Faults) -> obsdet::Result<Detector> {
    let options = Options { device: std::env::var("OBSDET_VK_DEVICE").ok(), validate: true, faults, lanes: None };
    Detector::with_vulkan(Backend::VkFast, Preset::Kinect.params(), &options)
}

/// Drops the detector and fails on any validation message it left (leaked
/// objects are reported while the device is destroyed).
fn drop_clean(d: Detector, messages: obsdet::vk::Messages, what: &str) {
    drop(d);
    let m = messages.take();
    assert!(m.is_empty(), "{what}: validation messages (leaks among them):\n{}", m.join("\n"));
}

/// Skips (None) without a device, as the other GPU tests do.
fn device_present() -> bool {
    common::vk_detector(Backend::VkFast, Preset::Kinect.params()).is_some()
}

/// A detector whose device is lost at its `submit`th queue submit; None
/// without a device.
fn losing_the_device_at(submit: u64) -> Option<Detector> {
    device_present().then(|| detector(Faults { device_lost_at: Some(submit), ..Faults::default() }).unwrap())
}

#[test]
fn out_of_memory_is_an_error_and_the_detector_recovers() {
    if !device_present() {
        return;
    }
    let cloud = common::scene(97, 61, 7);
    let want = obsdet::Detector::new(Backend::Cpu, Preset::Kinect.params()).unwrap().detect(&cloud).unwrap().mask;
    // Allocation 1 is made while the engine opens; 2–6 are a frame's five
    // buffers (cloud, staging, marks, readback, scratch).
    let e = detector(Faults { out_of_memory_at: Some(1), ..Faults::default() }).err().expect("opening fails");
    assert!(matches!(e, Error::VulkanCall { result: ash::vk::Result::ERROR_OUT_OF_DEVICE_MEMORY, .. }), "{e}");
    for n in 2..=6 {
        let mut d = detector(Faults { out_of_memory_at: Some(n), ..Faults::default() }).unwrap();
        let messages = d.engine().unwrap().messages();
        let e = d.detect(&cloud).expect_err("the frame cannot get its buffers");
        assert!(
            matches!(e, Error::VulkanCall { result: ash::vk::Result::ERROR_OUT_OF_DEVICE_MEMORY, .. }),
            "allocation {n}: {e}"
        );
        // The buffers made before the failure were freed; the next frame
        // allocates again and is exact.
        let got = d.detect(&cloud).unwrap();
        assert_eq!(got.mask, want, "allocation {n}: the frame after the failure");
        drop_clean(d, messages, &format!("allocation {n}"));
    }
}

#[test]
fn a_lost_device_is_an_error_and_stays_lost() {
    let Some(mut d) = losing_the_device_at(2) else { return };
    let cloud = common::scene(64, 48, 8);
    let messages = d.engine().unwrap().messages();
    d.detect(&cloud).expect("frame 1 runs");
    for frame in 2..=3 {
        let e = d.detect(&cloud).expect_err("the device is lost");
        assert!(matches!(e, Error::DeviceLost(_)), "frame {frame}: {e:?}");
        let text = e.to_string();
        assert!(text.contains("device lost") && text.contains("ERROR_DEVICE_LOST"), "frame {frame}: {text}");
        if frame == 3 {
            assert!(text.contains("create a new detector"), "{text}");
        }
    }
    drop_clean(d, messages, "after the loss");
}

#[test]
fn a_device_lost_while_frames_are_in_flight_fails_the_stream() {
    let Some(mut d) = losing_the_device_at(3) else { return };
    let cloud = common::scene(64, 48, 9);
    let mut p = d.pipelined(3).unwrap();
    assert!(p.push(&cloud).unwrap().is_none());
    assert!(p.push(&cloud).unwrap().is_none());
    let e = p.push(&cloud).expect_err("the third submit loses the device");
    assert!(matches!(e, Error::DeviceLost(_)), "{e:?}");
    // The frames still in flight then are not trusted either.
    let e = p.finish().expect_err("frames in flight at the loss");
    assert!(matches!(e, Error::DeviceLost(_)) && e.to_string().contains("in flight"), "{e}");
}
