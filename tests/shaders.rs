//! Every embedded SPIR-V module parses and validates with naga, and its
//! push-constant block and descriptor bindings match the Rust side.
#![cfg(feature = "vulkan")]
use naga::{AddressSpace, ResourceBinding};
use obsdet::vk::kernels::Kernel;
use obsdet::vk::pipeline::{Push, BINDINGS, ROUNDING_ENTRIES};

fn module(words: &[u32]) -> naga::Module {
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
    naga::front::spv::parse_u8_slice(&bytes, &naga::front::spv::Options::default()).expect("naga parses the SPIR-V")
}

#[test]
fn every_kernel_validates_and_matches_the_rust_layouts() {
    for (k, spirv) in Kernel::ALL.iter().flat_map(|k| k.passes().iter().map(move |p| (k, p.spirv))) {
        let m = module(spirv);
        // naga's SPIR-V front end types glslang's specialization-constant
        // work-group size composite wrongly (an InitializerExprType error on
        // a spec constant), so constant initializers are not validated;
        // everything else is.
        let flags = naga::valid::ValidationFlags::all() - naga::valid::ValidationFlags::CONSTANTS;
        naga::valid::Validator::new(flags, naga::valid::Capabilities::all())
            .validate(&m)
            .unwrap_or_else(|e| panic!("{k:?}: naga validation: {e:?}"));
        let gctx = m.to_ctx();
        let mut push = None;
        let mut bindings = vec![];
        for (_, var) in m.global_variables.iter() {
            let size = m.types[var.ty].inner.size(gctx);
            match (var.space, &var.binding) {
                (AddressSpace::Immediate, _) => push = Some(size),
                (AddressSpace::Storage { .. }, Some(ResourceBinding { group: 0, binding })) => {
                    bindings.push((*binding, ash::vk::DescriptorType::STORAGE_BUFFER, size))
                }
                (AddressSpace::Uniform, Some(ResourceBinding { group: 0, binding })) => {
                    bindings.push((*binding, ash::vk::DescriptorType::UNIFORM_BUFFER, size))
                }
                _ => {}
            }
        }
        assert_eq!(push, Some(std::mem::size_of::<Push>() as u32), "{k:?}: push-constant block size");
        bindings.sort_by_key(|b| b.0);
        let kinds: Vec<_> = bindings.iter().map(|b| (b.0, b.1)).collect();
        // Unused bindings are optimized out (K1/K2 need no rounding table);
        // the rest must be the Rust layout's.
        assert!(kinds.iter().all(|b| BINDINGS.contains(b)), "{k:?}: descriptor bindings {kinds:?} vs {BINDINGS:?}");
        if *k != Kernel::Fast {
            assert!(kinds.starts_with(&BINDINGS[..2]), "{k:?}: cloud and marks bindings: {kinds:?}");
        }
        if *k == Kernel::Fast {
            assert!(kinds.contains(&BINDINGS[3]), "every vk-fast pass uses the scratch buffer: {kinds:?}");
        }
        if *k == Kernel::K3 {
            assert_eq!(kinds, BINDINGS[..3].to_vec(), "K3 uses cloud, marks and the rounding table");
            let rounding = bindings.iter().find(|b| b.0 == 2).unwrap().2;
            assert_eq!(rounding as usize, ROUNDING_ENTRIES * 4, "rounding table size");
        }
    }
}

#[test]
fn the_rounding_table_makes_blocks_multiples_of_the_lanes() {
    for lanes in [4u32, 8, 16, 32, 64, 128] {
        let table = obsdet::vk::pipeline::rounding_table(lanes);
        for rw in (4..=512u32).step_by(4) {
            let class = (rw / 4) % (lanes.max(4) / 4); // as k3_proper.comp indexes it
            let step = table[class as usize];
            assert_eq!((rw * step) % lanes, 0, "L={lanes} rw={rw} step={step}");
            // The smallest such step: never more rounding than needed.
            assert!((1..step).all(|s| (rw * s) % lanes != 0), "L={lanes} rw={rw}");
        }
    }
}

#[test]
fn a_lane_count_is_a_power_of_two_up_to_128() {
    use obsdet::vk::pipeline::{check_lanes, parse_lanes};
    for l in [1u32, 2, 8, 32, 64, 128] {
        assert_eq!(check_lanes(l).unwrap(), l);
        assert_eq!(parse_lanes(&format!(" {l} ")).unwrap(), l);
    }
    for l in [0u32, 3, 48, 256] {
        let e = check_lanes(l).unwrap_err().to_string();
        assert!(e.contains(&l.to_string()) && e.contains("power of two"), "{e}");
    }
    // Refused before any Vulkan call, so this needs no device.
    let options = obsdet::vk::Options { lanes: Some(48), ..Default::default() };
    let e = obsdet::Detector::with_vulkan(obsdet::Backend::VkK3, obsdet::Preset::Kinect.params(), &options)
        .err()
        .expect("48 lanes is refused")
        .to_string();
    assert!(e.contains("lanes") && e.contains("48"), "{e}");
    for text in ["", "thirty-two", "-8", "48", "1024"] {
        let e = parse_lanes(text).unwrap_err().to_string();
        assert!(e.contains("OBSDET_VK_LANES") && e.contains(&format!("{text:?}")), "{e}");
    }
}
