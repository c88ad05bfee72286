//! The CDR decoders under hostile input (the fuzzing of issue 17): any
//! bytes, and valid messages with bytes changed or cut short, give a value
//! or an error, never a panic or an allocation beyond the message.
#![cfg(feature = "ros")]
use obsdet::ros::msgs::{self, CameraInfo, Header, Image, Imu, PointCloud2, PointField, Time};
use obsdet::ros::{cdr, frames};
use obsdet::Pinhole;
use proptest::prelude::*;

fn header() -> Header {
    Header { stamp: Time { sec: 12, nanosec: 345 }, frame_id: "cam".into() }
}

fn image(encoding: &str, width: u32, height: u32, step: u32, data: &[u8]) -> Vec<u8> {
    Image { header: header(), height, width, encoding: encoding.into(), is_bigendian: false, step, data }.encode()
}

fn cloud(offsets: [u32; 3], point_step: u32, width: u32, data: &[u8]) -> Vec<u8> {
    let fields = ["x", "y", "z"]
        .iter()
        .zip(offsets)
        .map(|(n, offset)| PointField { name: n.to_string(), offset, datatype: msgs::FLOAT32, count: 1 })
        .collect();
    let c = PointCloud2 {
        header: header(),
        height: 2,
        width,
        fields,
        is_bigendian: false,
        point_step,
        row_step: point_step * width,
        data,
        is_dense: false,
    };
    c.encode()
}

/// Every decoder and converter on `bytes`: whatever happens, no panic.
fn decode_all(bytes: &[u8]) {
    let camera = Pinhole::new(500.0, 500.0, 2.0, 2.0).unwrap();
    if let Ok(i) = Image::decode(bytes) {
        if (i.width as u64) * (i.height as u64) < 1 << 20 {
            let _ = frames::depth_frame(&i, &camera, 1000.0);
        }
    }
    if let Ok(c) = PointCloud2::decode(bytes) {
        if (c.width as u64) * (c.height as u64) < 1 << 20 {
            let _ = frames::cloud_frame(&c);
        }
    }
    let _ = CameraInfo::decode(bytes);
    let _ = Imu::decode(bytes);
    let _ = Header::decode_prefix(bytes, msgs::IMAGE);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
        decode_all(&bytes);
        let mut framed = vec![0, 1, 0, 0];
        framed.extend(&bytes);
        decode_all(&framed);
    }

    #[test]
    fn valid_messages_changed_or_cut(at in 0usize..400, value in any::<u8>(), cut in 0usize..400, which in 0usize..3) {
        let depth: Vec<u8> = (0..4 * 3 * 4).map(|k| k as u8).collect();
        let points = vec![0u8; 16 * 4 * 2];
        let mut bytes = match which {
            0 => image("16UC1", 4, 3, 8, &depth[..24]),
            1 => image("32FC1", 4, 3, 16, &depth),
            _ => cloud([4, 8, 12], 16, 4, &points),
        };
        if at < bytes.len() {
            bytes[at] = value;
        }
        bytes.truncate(cut.max(4));
        decode_all(&bytes);
    }
}

#[test]
fn images_decode_what_they_encode_and_padding_is_skipped() {
    // 2×2 16UC1 with a 2-byte pad per row: 1000, 2000 / 0, 4000 mm.
    let data = [0xe8, 0x03, 0xd0, 0x07, 0xff, 0xff, 0, 0, 0xa0, 0x0f, 0xff, 0xff];
    let bytes = image("16UC1", 2, 2, 6, &data);
    let i = Image::decode(&bytes).unwrap();
    assert_eq!((i.width, i.height, i.step, i.encoding.as_str(), i.header.stamp.nanosec), (2, 2, 6, "16UC1", 345));
    let f = frames::depth_frame(&i, &Pinhole::new(1.0, 1.0, 0.0, 0.0).unwrap(), 1000.0).unwrap();
    assert_eq!(f.cloud.z[..2], [1.0, 2.0]);
    assert!(f.cloud.z[2].is_nan() && f.cloud.z[3] == 4.0);
    // The last row needs no padding: 10 bytes do, 9 do not.
    let camera = Pinhole::new(1.0, 1.0, 0.0, 0.0).unwrap();
    assert!(frames::depth_frame(&Image::decode(&image("16UC1", 2, 2, 6, &data[..10])).unwrap(), &camera, 1e3).is_ok());
    let short = image("16UC1", 2, 2, 6, &data[..9]);
    let e = frames::depth_frame(&Image::decode(&short).unwrap(), &camera, 1000.0).unwrap_err().to_string();
    assert!(e.contains("9 data bytes, 2×2 with step 6 needs 10"), "{e}");
    let narrow = image("16UC1", 2, 2, 3, &data);
    let e = frames::depth_frame(&Image::decode(&narrow).unwrap(), &Pinhole::new(1.0, 1.0, 0.0, 0.0).unwrap(), 1000.0);
    assert!(e.unwrap_err().to_string().contains("step 3 is less than width 2 × 2 bytes"));
    let rgb = image("rgb8", 2, 2, 6, &data);
    let e = frames::depth_frame(&Image::decode(&rgb).unwrap(), &Pinhole::new(1.0, 1.0, 0.0, 0.0).unwrap(), 1000.0);
    assert!(e.unwrap_err().to_string().contains("encoding \"rgb8\": obsdet reads depth as 16UC1"));
}

#[test]
fn clouds_read_their_fields_at_their_offsets() {
    // 2×2 points of 20 bytes: z at 0, y at 8, x at 16.
    let mut data = vec![0u8; 20 * 4];
    for p in 0..4 {
        for (o, v) in [(16, p as f32), (8, 10.0 + p as f32), (0, 20.0 + p as f32)] {
            data[p * 20 + o..p * 20 + o + 4].copy_from_slice(&f32::to_le_bytes(v));
        }
    }
    let bytes = cloud([16, 8, 0], 20, 2, &data);
    let c = frames::cloud_frame(&PointCloud2::decode(&bytes).unwrap()).unwrap();
    assert!(c.is_organized());
    assert_eq!(
        (c.x.clone(), c.y.clone(), c.z.clone()),
        (vec![0., 1., 2., 3.], vec![10., 11., 12., 13.], vec![20., 21., 22., 23.])
    );
    let bad = cloud([16, 8, 18], 20, 2, &data);
    let e = frames::cloud_frame(&PointCloud2::decode(&bad).unwrap()).unwrap_err().to_string();
    assert!(e.contains("field z at offset 18 overruns point_step 20"), "{e}");
    let short = cloud([16, 8, 0], 20, 2, &data[..60]);
    let e = frames::cloud_frame(&PointCloud2::decode(&short).unwrap()).unwrap_err().to_string();
    assert!(e.contains("60 data bytes"), "{e}");
}

#[test]
fn a_claimed_length_beyond_the_message_is_refused_before_allocation() {
    let mut w = cdr::Writer::new();
    w.i32(0);
    w.u32(0);
    w.string("f");
    w.u32(1); // height
    w.u32(1); // width
    w.u32(u32::MAX); // fields: four billion claimed
    let e = PointCloud2::decode(&w.finish()).unwrap_err().to_string();
    assert!(e.contains("fields: 4294967295 elements claimed"), "{e}");
}

/// What the fuzzer found: a 0-wide image of 922 million rows made the
/// conversion visit every empty row (10 s); it is refused before any.
#[test]
fn fuzz_regressions() {
    let path = format!("{}/tests/fuzz-regressions/ros-image-zero-width.cdr", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(path).unwrap();
    let image = Image::decode(&bytes).unwrap();
    assert_eq!(image.width, 0);
    let e = frames::depth_frame(&image, &Pinhole::new(1.0, 1.0, 0.0, 0.0).unwrap(), 1000.0).unwrap_err().to_string();
    assert!(e.contains("is empty"), "{e}");
}

/// The fuzz seeds were serialized by the Python rosbags package: obsdet
/// reads them as rosbags wrote them.
#[test]
fn messages_serialized_by_rosbags_decode() {
    let seed =
        |name: &str| std::fs::read(format!("{}/fuzz/seeds/ros_msgs/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let c = frames::cloud_frame(&PointCloud2::decode(&seed("cloud_offsets")).unwrap()).unwrap();
    assert_eq!(
        (c.x.clone(), c.y.clone(), c.z.clone()),
        (vec![4., 9., 14., 19.], vec![2., 7., 12., 17.], vec![0., 5., 10., 15.])
    );
    let (big, padded) = (seed("image_32fc1_big"), seed("image_16uc1_padded"));
    let i = Image::decode(&big).unwrap();
    assert!(i.is_bigendian && i.header.frame_id == "cam" && i.header.stamp == Time { sec: 1, nanosec: 2 });
    let f = frames::depth_frame(&i, &Pinhole::new(1.0, 1.0, 0.0, 0.0).unwrap(), 1000.0).unwrap();
    assert_eq!((f.cloud.z[0], f.cloud.z[1], f.cloud.z[3]), (1.0, 2.0, 0.5));
    let i = Image::decode(&padded).unwrap();
    assert_eq!((i.width, i.height, i.step, i.data.len()), (4, 3, 10, 30));
    assert_eq!(Imu::decode(&seed("imu")).unwrap().linear_acceleration, [0.0, -9.8, 0.1]);
    let info = CameraInfo::decode(&seed("camera_info")).unwrap();
    assert_eq!((info.width, info.height, info.k), (640, 480, [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0]));
}
