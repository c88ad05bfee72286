//! The conventions robot people use: ROS camera_info.yaml, float32 depth
//! TIFFs (how 32FC1 is saved), --depth-unit beside --depth-scale with a
//! warning for a scale that cannot be right, and `--mask -`.
mod common;
use common::{obsdet, out_dir, shared, text};
use std::path::Path;
use std::process::Command;

const FLAGS: [&str; 8] = ["--fx", "525", "--fy", "525", "--cx", "319.5", "--cy", "239.5"];

fn detect(args: &[&str]) -> std::process::Output {
    let mut all = vec!["detect", "--backend", "cpu", "--level", "camera"];
    all.extend(args);
    obsdet(&all)
}

fn mask_of(args: &[&str], out: &Path) -> Vec<u8> {
    let mut all = args.to_vec();
    all.extend(["--mask", out.to_str().unwrap()]);
    let o = detect(&all);
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    std::fs::read(out).unwrap()
}

#[test]
fn a_ros_camera_yaml_is_a_camera_file() {
    let Some(milk) = shared("kinect/milk_cartoon_depth_mm.png") else { return };
    let dir = out_dir("camera-yaml");
    let yaml = dir.join("camera_info.yaml");
    std::fs::write(
        &yaml,
        "image_width: 640\nimage_height: 480\ncamera_name: depth\ncamera_matrix:\n  rows: 3\n  cols: 3\n  \
         data: [525, 0, 319.5, 0, 525.0, 239.5, 0, 0, 1]\ndistortion_model: plumb_bob\n",
    )
    .unwrap();
    let m = milk.to_str().unwrap();
    let mut flags = vec![m];
    flags.extend(FLAGS);
    let by_flags = mask_of(&flags, &dir.join("flags.png"));
    let by_yaml = mask_of(&[m, "--camera", yaml.to_str().unwrap()], &dir.join("yaml.png"));
    assert!(by_flags == by_yaml);
    std::fs::write(
        &yaml,
        "image_width: 320\nimage_height: 240\ncamera_matrix: {data: [262.5, 0, 159.75, 0, 262.5, 119.75, 0, 0, 1]}\n",
    )
    .unwrap();
    let o = detect(&[m, "--camera", yaml.to_str().unwrap()]);
    assert!(
        !o.status.success() && text(&o).contains("the image is 640×480, its camera file is for 320×240 images"),
        "{}",
        text(&o)
    );
    std::fs::write(&yaml, "image_width: 640\nimage_height: 480\ncamera_matrix: {data: [1, 2, 3]}\n").unwrap();
    let o = detect(&[m, "--camera", yaml.to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).contains("camera_matrix.data has 3 values, K needs 9"), "{}", text(&o));
}

#[test]
fn a_float_tiff_in_metres_reads_as_the_millimetre_image() {
    let Some(milk) = shared("kinect/milk_cartoon_depth_mm.png") else { return };
    let dir = out_dir("float-tiff");
    let image = obsdet::io::png::read_u16(&milk).unwrap();
    let metres: Vec<f32> = image.data.iter().map(|&d| obsdet::io::depth::metres(d, 1000.0)).collect();
    let tif = dir.join("depth_m.tiff");
    let mut file = std::fs::File::create(&tif).unwrap();
    let mut encoder = tiff::encoder::TiffEncoder::new(&mut file).unwrap();
    encoder.write_image::<tiff::encoder::colortype::Gray32Float>(640, 480, &metres).unwrap();
    drop(file);
    let mut png_flags = vec![milk.to_str().unwrap()];
    png_flags.extend(FLAGS);
    let mut tif_flags = vec![tif.to_str().unwrap()];
    tif_flags.extend(FLAGS);
    let from_png = mask_of(&png_flags, &dir.join("png.png"));
    let from_tif = mask_of(&tif_flags, &dir.join("tif.png"));
    assert!(from_png == from_tif, "the float TIFF's mask differs from the PNG's");
    tif_flags.push("--disparity");
    let o = detect(&tif_flags);
    assert!(!o.status.success() && text(&o).contains("holds depth in metres, not disparity"), "{}", text(&o));
}

#[test]
fn depth_unit_is_the_inverse_scale_and_a_wrong_scale_is_named() {
    let Some(milk) = shared("kinect/milk_cartoon_depth_mm.png") else { return };
    let dir = out_dir("depth-unit");
    let mut flags = vec![milk.to_str().unwrap()];
    flags.extend(FLAGS);
    let plain = mask_of(&flags, &dir.join("plain.png"));
    let mut unit = flags.clone();
    unit.extend(["--depth-unit", "0.001"]);
    assert!(mask_of(&unit, &dir.join("unit.png")) == plain);
    let mut wrong = flags.clone();
    wrong.extend(["--depth-scale", "0.001"]);
    let o = detect(&wrong);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        err.contains("warning:")
            && err.contains("median depth is")
            && err.contains("--depth-scale")
            && err.contains("--depth-unit"),
        "{err}"
    );
    let o = detect(&flags);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"), "{}", text(&o));
    let mut both = flags.clone();
    both.extend(["--depth-scale", "1000", "--depth-unit", "0.001"]);
    let o = detect(&both);
    assert!(
        !o.status.success() && text(&o).contains("--depth-scale and --depth-unit both give the depth unit"),
        "{}",
        text(&o)
    );
    let mut bad = flags.clone();
    bad.extend(["--depth-unit", "-2"]);
    let o = detect(&bad);
    assert!(!o.status.success() && text(&o).contains("depth-unit: -2 must be a finite number > 0"), "{}", text(&o));
}

#[test]
fn mask_dash_is_standard_output_and_never_a_file() {
    let Some(milk) = shared("kinect/milk_cartoon_depth_mm.png") else { return };
    let dir = out_dir("mask-dash");
    let mut flags = vec![milk.to_str().unwrap()];
    flags.extend(FLAGS);
    let file = mask_of(&flags, &dir.join("mask.png"));
    let mut args = vec!["detect", "--backend", "cpu", "--level", "camera", "--mask", "-"];
    args.extend(&flags);
    let o = Command::new(env!("CARGO_BIN_EXE_obsdet")).args(&args).current_dir(&dir).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(o.stdout == file, "standard output is not the mask PNG");
    assert!(String::from_utf8_lossy(&o.stderr).contains("obstacles"), "the summary line goes to stderr");
    assert!(!dir.join("-").exists());
    let mut two = vec!["detect", "--mask", "-", flags[0]];
    two.extend(&flags);
    let o = Command::new(env!("CARGO_BIN_EXE_obsdet")).args(&two).current_dir(&dir).output().unwrap();
    assert!(!o.status.success() && text(&o).contains("--mask - writes one PNG to standard output"), "{}", text(&o));
    let mut json = vec!["detect", "--json", "-"];
    json.extend(&flags);
    let o = Command::new(env!("CARGO_BIN_EXE_obsdet")).args(&json).current_dir(&dir).output().unwrap();
    assert!(
        !o.status.success() && text(&o).contains("--json -: only --mask writes to standard output"),
        "{}",
        text(&o)
    );
    assert!(!dir.join("-").exists());
}
