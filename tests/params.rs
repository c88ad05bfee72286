//! Parameter validation, Table I presets and the derived f32 constants.
use obsdet::{Error, Params, Preset};

fn rejected(ht: f64, hmax: f64, theta: f64, focal: f64) -> &'static str {
    match Params::new(ht, hmax, theta, focal) {
        Err(Error::Param { name, .. }) => name,
        other => panic!("({ht}, {hmax}, {theta}, {focal}) accepted: {other:?}"),
    }
}

#[test]
fn every_bad_parameter_is_named() {
    assert_eq!(rejected(f64::NAN, 0.2, 45.0, 420.0), "H_T");
    assert_eq!(rejected(0.0, 0.2, 45.0, 420.0), "H_T");
    assert_eq!(rejected(-0.1, 0.2, 45.0, 420.0), "H_T");
    assert_eq!(rejected(0.2, 0.2, 45.0, 420.0), "H_max");
    assert_eq!(rejected(0.3, 0.2, 45.0, 420.0), "H_max");
    assert_eq!(rejected(0.07, f64::INFINITY, 45.0, 420.0), "H_max");
    assert_eq!(rejected(0.07, 0.2, 0.0, 420.0), "theta_T");
    assert_eq!(rejected(0.07, 0.2, 90.0, 420.0), "theta_T");
    assert_eq!(rejected(0.07, 0.2, -5.0, 420.0), "theta_T");
    assert_eq!(rejected(0.07, 0.2, f64::NAN, 420.0), "theta_T");
    assert_eq!(rejected(0.07, 0.2, 45.0, 0.0), "focal");
    assert_eq!(rejected(0.07, 0.2, 45.0, -1.0), "focal");
    assert_eq!(rejected(0.07, 0.2, 45.0, 1e300), "focal");
}

#[test]
fn table_one_presets() {
    let k = Preset::Kinect.params();
    assert_eq!((k.ht, k.hmax, k.theta_deg, k.focal), (0.07, 0.20, 45.0, 420.0));
    let s = Preset::Stereo.params();
    assert_eq!((s.ht, s.hmax, s.theta_deg, s.focal), (0.27, 0.40, 45.0, 630.0));
    let l: Preset = "lidar".parse().unwrap();
    assert_eq!((l.params().ht, l.params().hmax, l.params().theta_deg), (0.15, 0.60, 45.0));
    let e = "sonar".parse::<Preset>().unwrap_err().to_string();
    assert!(e.contains("unknown preset \"sonar\" (kinect, stereo, lidar)"), "{e}");
}

#[test]
fn derived_constants_are_f64_rounded_once() {
    let d = Preset::Kinect.params().derived();
    assert_eq!(d.window.c_lo, (420.0f64 * 0.07) as f32);
    assert_eq!(d.window.c_hi, (420.0f64 * 0.20) as f32);
    assert_eq!(d.window.c_h, (420.0f64 * (0.20 - 0.07)) as f32);
    let cw = 2.0 * 420.0 * (45.0f64.to_radians()).tan() * 0.20;
    assert_eq!(d.window.c_w, cw as f32);
    assert_eq!(d.window.c_a, (cw / 2.0) as f32);
    assert_eq!(d.predicate.s2, (45.0f64.to_radians().sin().powi(2)) as f32);
    assert_eq!((d.predicate.ht, d.predicate.hmax), (0.07f32, 0.2f32));
}
