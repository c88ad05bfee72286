//! Properties on generated clouds (proptest): every backend equals its CPU
//! twin, every mask lies within the full mask, and invalid points change
//! nothing: re-encoding them, or adding invalid rows below the image.
mod common;
use obsdet::{Backend, Cloud, Detector, Mask, Params};
use proptest::prelude::*;

/// One pixel: valid points on a few depth layers (so that pairs exist),
/// or one of the invalid encodings.
fn pixel() -> impl Strategy<Value = [f32; 3]> {
    prop_oneof![
        8 => (-1.0f32..1.0, -0.6f32..0.6, prop_oneof![0.4f32..0.6, 1.0f32..1.3, 2.5f32..3.0]).prop_map(|(x, y, z)| [x, y, z]),
        1 => Just([f32::NAN, 0.0, 1.0]),
        1 => Just([0.1, 0.1, 0.0]),
        1 => Just([0.1, f32::INFINITY, 1.0]),
        1 => Just([0.1, 0.1, -2.0]),
    ]
}

fn cloud() -> impl Strategy<Value = Cloud> {
    (1u32..20, 1u32..20).prop_flat_map(|(w, h)| {
        proptest::collection::vec(pixel(), (w * h) as usize).prop_map(move |p| {
            let (x, y, z) =
                (p.iter().map(|p| p[0]).collect(), p.iter().map(|p| p[1]).collect(), p.iter().map(|p| p[2]).collect());
            Cloud::new(w, h, x, y, z).unwrap()
        })
    })
}

fn params() -> impl Strategy<Value = Params> {
    (0.02f64..0.2, 1.5f64..4.0, 5.0f64..85.0, 10.0f64..60.0)
        .prop_map(|(ht, k, theta, focal)| Params::new(ht, ht * k, theta, focal).unwrap())
}

fn detect(b: Backend, p: Params, c: &Cloud) -> Mask {
    Detector::new(b, p).unwrap().detect(c).unwrap().mask
}

proptest! {
    #[test]
    fn cpu_backends_agree_and_stay_within_full(c in cloud(), p in params()) {
        let full = detect(Backend::CpuFull, p, &c);
        let multi = detect(Backend::CpuMulti, p, &c);
        prop_assert_eq!(&detect(Backend::CpuSingle, p, &c), &multi);
        prop_assert_eq!(&detect(Backend::Cpu, p, &c), &multi);
        for b in [Backend::CpuMulti, Backend::CpuK1, Backend::CpuK2] {
            prop_assert_eq!(detect(b, p, &c).count_not_in(&full), 0, "{} ⊄ full", b);
        }
    }

    #[test]
    fn re_encoding_invalid_points_changes_nothing(c in cloud(), p in params()) {
        let mut other = c.clone();
        for i in 0..c.len() {
            if !c.is_valid(i) {
                (other.x[i], other.y[i], other.z[i]) = (1e9, -3.0, -0.5);
            }
        }
        for b in [Backend::Cpu, Backend::CpuFull, Backend::CpuK2] {
            prop_assert_eq!(detect(b, p, &c), detect(b, p, &other), "{}", b);
        }
    }

    #[test]
    fn invalid_rows_below_change_nothing(c in cloud(), p in params(), rows in 1u32..6) {
        // K = max(W, H) caps the windows; keep it unchanged.
        prop_assume!(c.height() + rows <= c.width());
        let (w, h) = (c.width(), c.height() + rows);
        let pad = |v: &[f32]| v.iter().copied().chain(std::iter::repeat_n(f32::NAN, (rows * w) as usize)).collect();
        let taller = Cloud::new(w, h, pad(&c.x), pad(&c.y), pad(&c.z)).unwrap();
        for b in [Backend::Cpu, Backend::CpuK1, Backend::CpuFull] {
            let m = detect(b, p, &taller);
            prop_assert_eq!(&m.data[..c.len()], &detect(b, p, &c).data[..], "{}", b);
            prop_assert!(m.data[c.len()..].iter().all(|&v| v == 0));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
    #[test]
    fn vulkan_backends_equal_their_cpu_twins(c in cloud(), p in params()) {
        for b in Backend::VULKAN {
            let Some(mut d) = common::vk_detector(b, p) else { return Ok(()) };
            let got = d.detect(&c).unwrap().mask;
            prop_assert_eq!(&got, &detect(b.cpu_twin(), p, &c), "{}", b);
            common::assert_no_validation_messages(&mut d);
        }
    }
}
