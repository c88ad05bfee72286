//! Every reader against the shared files, round trips, and malformed input.
mod common;
use obsdet::io::{self, camera::CameraFile, depth::Image16, pcd, ImageOptions};
use obsdet::{Cloud, Error};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("obsdet-readers-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn format_error(result: obsdet::Result<impl std::fmt::Debug>, needle: &str) {
    match result {
        Err(e @ (Error::Format { .. } | Error::Param { .. } | Error::Unsupported(_))) => {
            assert!(e.to_string().contains(needle), "error {e:?} does not mention {needle:?}")
        }
        other => panic!("expected an error mentioning {needle:?}, got {other:?}"),
    }
}

#[test]
fn pcd_binary_compressed_shared_frames() {
    let Some(path) = common::shared("kinect/milk_cartoon.pcd") else {
        return;
    };
    let c = pcd::read(&path).unwrap();
    assert_eq!((c.width(), c.height(), c.is_organized()), (640, 480, true));
    assert_eq!(c.valid_count(), 241_407);
    // The PCD and the depth PNG are the same frame: z agrees to the mm.
    let Some(png) = common::shared("kinect/milk_cartoon_depth_mm.png") else {
        return;
    };
    let d =
        io::load(&png, &ImageOptions { camera: Some(common::kinect_camera()), disparity: false, ..Default::default() })
            .unwrap()
            .cloud;
    let i = 240 * 640 + 320;
    assert!(c.is_valid(i) && (c.z[i] - d.z[i]).abs() < 0.0011, "{} vs {}", c.z[i], d.z[i]);
    assert!((c.x[i] - d.x[i]).abs() < 0.002 && (c.y[i] - d.y[i]).abs() < 0.002);
    let Some(mug) = common::shared("stereo/mug_table_stereo.pcd") else {
        return;
    };
    let m = pcd::read(&mug).unwrap();
    assert_eq!((m.width(), m.height()), (640, 480));
    let share = m.valid_count() as f64 / m.len() as f64;
    assert!((0.67..0.69).contains(&share), "68 % valid, found {share}");
}

#[test]
fn pcd_round_trips_in_all_three_encodings() {
    let cloud = common::scene(23, 17, 11);
    for (encoding, name) in
        [(pcd::Encoding::Ascii, "a.pcd"), (pcd::Encoding::Binary, "b.pcd"), (pcd::Encoding::BinaryCompressed, "c.pcd")]
    {
        let path = tmp(name);
        pcd::write(&path, 23, 17, [&cloud.x, &cloud.y, &cloud.z], encoding).unwrap();
        let back = pcd::read(&path).unwrap();
        assert_eq!((back.width(), back.height()), (23, 17));
        for i in 0..cloud.len() {
            for (a, b) in [(cloud.x[i], back.x[i]), (cloud.y[i], back.y[i]), (cloud.z[i], back.z[i])] {
                assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{encoding:?} point {i}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn pcd_fields_in_any_order_with_others_and_doubles() {
    let text = "VERSION 0.7\nFIELDS rgb z normal_x x y\nSIZE 4 8 4 4 4\nTYPE U F F F F\nCOUNT 1 1 3 1 1\n\
                WIDTH 2\nHEIGHT 2\nPOINTS 4\nDATA ascii\n\
                7 1.5 0 0 0 0.1 0.2\n7 nan 0 0 0 1 2\n7 2.5 0 0 0 0.3 0.4\n7 3 0 0 0 -1 -2\n";
    let c = pcd::parse(text.as_bytes()).unwrap();
    assert_eq!((c.x[0], c.y[0], c.z[0]), (0.1, 0.2, 1.5));
    assert!(c.z[1].is_nan() && !c.is_valid(1));
    assert_eq!((c.x[3], c.y[3], c.z[3]), (-1.0, -2.0, 3.0));
    // Binary with a leading padding field and x y z out of order.
    let mut bin =
        b"FIELDS pad y z x\nSIZE 2 4 4 4\nTYPE U F F F\nCOUNT 1 1 1 1\nWIDTH 1\nHEIGHT 2\nDATA binary\n".to_vec();
    for (y, z, x) in [(1.0f32, 2.0f32, 3.0f32), (4.0, 5.0, 6.0)] {
        bin.extend([9u8, 9]);
        bin.extend(y.to_le_bytes().iter().chain(&z.to_le_bytes()).chain(&x.to_le_bytes()));
    }
    let c = pcd::parse(&bin).unwrap();
    assert_eq!((c.x[1], c.y[1], c.z[1]), (6.0, 4.0, 5.0));
}

#[test]
fn unorganized_pcd_is_marked_and_refused_by_projected_policies() {
    let path = tmp("flat.pcd");
    let cloud = common::scene(40, 1, 2);
    pcd::write(&path, 40, 1, [&cloud.x, &cloud.y, &cloud.z], pcd::Encoding::Binary).unwrap();
    let c = pcd::read(&path).unwrap();
    assert!(!c.is_organized());
    let e = obsdet::Detector::new(obsdet::Backend::CpuMulti, obsdet::Preset::Kinect.params())
        .unwrap()
        .detect(&c)
        .unwrap_err();
    assert!(e.to_string().contains("HEIGHT 1"), "{e}");
}

#[test]
fn malformed_pcd_files() {
    let good = pcd::to_bytes(4, 3, [&[1.0; 12], &[1.0; 12], &[1.0; 12]], pcd::Encoding::BinaryCompressed);
    let header_end = good.windows(5).position(|w| w == b"DATA ").unwrap();
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (vec![], "header ends"),
        (b"garbage\x00\xff\n".to_vec(), "not text"),
        (good[..header_end].to_vec(), "header ends"),
        (good[..good.len() - 5].to_vec(), "compressed bytes"),
        (b"FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2\n".to_vec(), "x, y and z"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F I\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n".to_vec(), "must be a float"),
        (b"FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n".to_vec(), "3 FIELDS but 2 SIZE"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nHEIGHT 3\nDATA ascii\n".to_vec(), "empty"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 99999999\nHEIGHT 99999999\nDATA binary\n".to_vec(), "larger than"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 3\nDATA ascii\n".to_vec(), "POINTS 3"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nDATA ascii\n1 2 3\n".to_vec(), "has 1 points"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 two 3\n".to_vec(), "not a number"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nDATA binary\n123".to_vec(), "binary data has 3 bytes"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA lzma\n".to_vec(), "DATA \"lzma\""),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA binary_compressed\n\x01\x00\x00\x00\x0c\x00\x00\x00\xff".to_vec(), "LZF"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA binary_compressed\n\x01\x00\x00\x00\x0d\x00\x00\x00\x00".to_vec(), "need 12"),
        (b"BOGUS 1\n".to_vec(), "unknown header line"),
    ];
    for (bytes, needle) in cases {
        format_error(pcd::parse(&bytes), needle);
    }
    // A back-reference before the start of the output.
    format_error(io::lzf::decompress(&[0xe0, 0x00, 0x05], 9), "back-reference");
    assert!(matches!(pcd::read(Path::new("/nonexistent/x.pcd")), Err(Error::Io { .. })));
}

#[test]
fn depth_png_tum_and_tiff_grabber() {
    let Some(tum) = common::shared("kinect/tum_depth.png") else {
        return;
    };
    let img = io::png::read_u16(&tum).unwrap();
    assert_eq!((img.width, img.height), (640, 480));
    let camera = CameraFile { depth_scale: 5000.0, ..common::kinect_camera() };
    let c = io::load(&tum, &ImageOptions { camera: Some(camera.clone()), disparity: false, ..Default::default() })
        .unwrap()
        .cloud;
    let i = img.data.iter().position(|&d| d != 0).unwrap();
    assert_eq!(c.z[i], (img.data[i] as f64 / 5000.0) as f32);
    let (u, v) = ((i % 640) as f64, (i / 640) as f64);
    assert!((c.x[i] as f64 - (u - 319.5) * c.z[i] as f64 / 525.0).abs() < 1e-6);
    assert!((c.y[i] as f64 - (v - 239.5) * c.z[i] as f64 / 525.0).abs() < 1e-6);
    assert_eq!(c.valid_count(), img.data.iter().filter(|&&d| d != 0).count());

    let Some(tiff) = common::shared("kinect/grabber_depth_mm.tiff") else {
        return;
    };
    let t = io::tiff::read_u16(&tiff).unwrap();
    assert_eq!((t.width, t.height), (640, 480));
    let valid = t.data.iter().filter(|&&d| d != 0).count();
    assert!(valid > 100_000, "{valid}");
    let Some(xml) = common::shared("kinect/grabber_intrinsics.xml") else {
        return;
    };
    let cam = CameraFile::read(&xml).unwrap();
    assert_eq!((cam.fx, cam.fy, cam.cx, cam.cy, cam.depth_scale), (525.0, 525.0, 320.0, 240.0, 1000.0));
    let c = io::load(&tiff, &ImageOptions { camera: Some(cam), disparity: false, ..Default::default() }).unwrap().cloud;
    assert_eq!(c.valid_count(), valid);
    // RGB companions read as 8-bit RGB.
    let Some(rgb) = common::shared("kinect/grabber_rgb.tiff") else {
        return;
    };
    assert_eq!(io::tiff::read_rgb(&rgb).unwrap().data.len(), 640 * 480 * 3);
    let Some(rgb) = common::shared("kinect/tum_color.png") else {
        return;
    };
    assert_eq!(io::png::read_rgb(&rgb).unwrap().data.len(), 640 * 480 * 3);
}

#[test]
fn kitti_disparity_to_depth() {
    let Some(path) = common::shared("stereo/kitti2015_000005_10_disparity.png") else {
        return;
    };
    let img = io::png::read_u16(&path).unwrap();
    assert_eq!((img.width, img.height), (1242, 375));
    let camera = common::kitti_camera();
    let c = io::load(&path, &ImageOptions { camera: Some(camera.clone()), disparity: true, ..Default::default() })
        .unwrap()
        .cloud;
    let i = img.data.iter().position(|&d| d != 0).unwrap();
    let expected = 721.5377 * 0.5327 / (img.data[i] as f64 / 256.0);
    assert!((c.z[i] as f64 - expected).abs() < 1e-4);
    assert_eq!(c.valid_count(), img.data.iter().filter(|&&d| d != 0).count());
    // Without a baseline: a named error.
    let no_b = CameraFile { baseline: None, ..camera };
    format_error(
        io::load(&path, &ImageOptions { camera: Some(no_b), disparity: true, ..Default::default() }),
        "baseline",
    );
}

#[test]
fn malformed_images_and_camera_files() {
    let garbage = tmp("garbage.png");
    std::fs::write(&garbage, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    format_error(io::png::read_u16(&garbage), "not a readable PNG");
    let tiff = tmp("garbage.tiff");
    std::fs::write(&tiff, b"II*\x00garbage").unwrap();
    format_error(io::tiff::read_u16(&tiff), "TIFF");
    // 8-bit PNG where a 16-bit depth image is needed.
    let rgb = tmp("rgb.png");
    io::png::write_mask(&rgb, &obsdet::Mask::new(2, 2, vec![0, 1, 0, 1])).unwrap();
    format_error(io::png::read_u16(&rgb), "16-bit grayscale");
    // Truncated PNG.
    let depth = tmp("depth.png");
    io::png::write_u16(&depth, &Image16 { width: 64, height: 64, data: (0..4096).map(|i| i as u16).collect() })
        .unwrap();
    let bytes = std::fs::read(&depth).unwrap();
    std::fs::write(&depth, &bytes[..bytes.len() / 2]).unwrap();
    format_error(io::png::read_u16(&depth), "PNG");
    // A depth image without intrinsics, and with bad ones.
    std::fs::write(&depth, &bytes).unwrap();
    format_error(io::load(&depth, &ImageOptions::default()), "intrinsics");
    let bad = CameraFile { fx: -1.0, ..common::kinect_camera() };
    format_error(io::load(&depth, &ImageOptions { camera: Some(bad), disparity: false, ..Default::default() }), "fx");
    let bad = CameraFile { depth_scale: 0.0, ..common::kinect_camera() };
    format_error(
        io::load(&depth, &ImageOptions { camera: Some(bad), disparity: false, ..Default::default() }),
        "depth-scale",
    );
    // Camera files.
    let toml = tmp("cam.toml");
    std::fs::write(&toml, "fx = 500\nfy = 501\ncx = 320\ncy = 240\ndepth_scale = 5000\n").unwrap();
    assert_eq!(CameraFile::read(&toml).unwrap().depth_scale, 5000.0);
    std::fs::write(&toml, "fx = 500\nfy = 501\ncx = 320\n").unwrap();
    format_error(CameraFile::read(&toml), "cy");
    std::fs::write(&toml, "fx = 500\nfy = 0\ncx = 320\ncy = 1\n").unwrap();
    format_error(CameraFile::read(&toml), "fy");
    let json = tmp("cam.json");
    std::fs::write(&json, r#"{"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "baseline": 0.1}"#).unwrap();
    assert_eq!(CameraFile::read(&json).unwrap().baseline, Some(0.1));
    std::fs::write(&json, r#"{"fx": "wide"}"#).unwrap();
    format_error(CameraFile::read(&json), "camera JSON");
    let xml = tmp("cam.xml");
    std::fs::write(&xml, "<depth><focal_length_x>abc</focal_length_x></depth>").unwrap();
    format_error(CameraFile::read(&xml), "not a number");
    format_error(io::load(Path::new("frame.bmp"), &ImageOptions::default()), "unknown input type");
    format_error(Cloud::new(0, 5, vec![], vec![], vec![]), "empty");
    format_error(Cloud::new(2, 2, vec![0.0; 4], vec![0.0; 3], vec![0.0; 4]), "y has 3 values");
}

/// Inputs the fuzzers (fuzz/) found, kept as regression tests.
#[test]
fn fuzz_regressions() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions");
    // A 1242×2130706432 16-bit PNG header (found by fuzz/run.sh png16, CRCs
    // made valid): 5 TB claimed, refused before allocation.
    let png = std::fs::read(dir.join("png16-huge-height.png")).unwrap();
    format_error(io::png::decode_u16("huge.png", &png), "more than obsdet decodes");
    format_error(io::png::read_rgb(&dir.join("png16-huge-height.png")), "more than obsdet decodes");
}

#[test]
fn the_grabber_xml_is_read_as_xml() {
    let xml = tmp("commented.xml");
    std::fs::write(
        &xml,
        "<?xml version=\"1.0\"?>\n<intrinsics>\n<!-- <principal_point_y>999</principal_point_y> -->\n<depth>\
         <focal_length_x>525</focal_length_x><focal_length_y> 526 </focal_length_y>\
         <principal_point_x>319.5</principal_point_x><principal_point_y>239.5</principal_point_y>\
         </depth></intrinsics>\n",
    )
    .unwrap();
    let c = CameraFile::read(&xml).unwrap();
    assert_eq!((c.fx, c.fy, c.cx, c.cy), (525.0, 526.0, 319.5, 239.5), "a commented-out element is not a value");
    std::fs::write(&xml, "<depth><focal_length_x>525</focal_length_x>").unwrap();
    format_error(CameraFile::read(&xml), "not well-formed XML");
}

#[test]
fn pcd_data_after_the_last_point_is_an_error() {
    let c = common::scene(6, 4, 1);
    // (binary_compressed files may end with padding, as PCL writes them.)
    for encoding in [pcd::Encoding::Ascii, pcd::Encoding::Binary] {
        let mut bytes = pcd::to_bytes(6, 4, [&c.x, &c.y, &c.z], encoding);
        assert!(pcd::parse(&bytes).is_ok());
        bytes.extend_from_slice(if encoding == pcd::Encoding::Ascii { b"1 2 3\n" } else { b"\x01\x02\x03\x04" });
        let e = pcd::parse(&bytes).unwrap_err().to_string();
        assert!(e.contains("after") || e.contains("more than"), "{encoding:?}: {e}");
    }
}

#[test]
fn an_empty_obstacle_pcd_reads_back() {
    let path = tmp("empty.pcd");
    pcd::write(&path, 0, 1, [&[], &[], &[]], pcd::Encoding::Binary).unwrap();
    let c = pcd::read(&path).unwrap();
    assert!(c.is_empty() && !c.is_organized());
    // cpu-full takes it (no obstacles); projected policies refuse it as unorganized.
    let mut d = obsdet::Detector::new(obsdet::Backend::CpuFull, obsdet::Preset::Kinect.params()).unwrap();
    assert_eq!(d.detect(&c).unwrap().mask.count(), 0);
}

#[test]
fn sizes_beyond_the_frame_cap_are_refused_before_allocation() {
    use obsdet::cloud::{pixel_count, MAX_PIXELS};
    assert!(pixel_count(8192, 8192).is_ok());
    format_error(pixel_count(8193, 8192), "more than obsdet takes");
    format_error(pixel_count(65535, 65535), "more than obsdet takes");
    assert_eq!(MAX_PIXELS, 8192 * 8192);
    // A binary_compressed PCD claiming 8192² points from 16 bytes: more than
    // LZF can expand, refused before any allocation.
    let mut bytes = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 8192\nHEIGHT 8192\n\
                      POINTS 67108864\nDATA binary_compressed\n"
        .to_vec();
    bytes.extend_from_slice(&16u32.to_le_bytes());
    bytes.extend_from_slice(&(8192u32 * 8192 * 12).to_le_bytes());
    bytes.extend_from_slice(&[0u8; 16]);
    format_error(pcd::parse(&bytes), "LZF");
    let too_big = String::from_utf8(bytes[..bytes.len() - 24].to_vec()).unwrap().replace("8192\n", "16384\n");
    format_error(pcd::parse(too_big.as_bytes()), "larger than");
}
