//! Every embedded SPIR-V module parses and validates with naga, and its
//! push-constant block and descriptor bindings match the Rust side.
#![cfg(feature = "vulkan")]
use naga::{AddressSpace, ResourceBinding};
use obsdet::vk::kernels::Kernel;
use obsdet::vk::layout::{Kind, Scalar, BINDINGS, PUSH_MEMBERS, ROUNDING_ENTRIES};
use obsdet::vk::pipeline::Push;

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
                (AddressSpace::Immediate, _) => push = Some((size, members(&m, var.ty))),
                (AddressSpace::Storage { .. }, Some(ResourceBinding { group: 0, binding })) => {
                    bindings.push((*binding, Kind::Storage, size))
                }
                (AddressSpace::Uniform, Some(ResourceBinding { group: 0, binding })) => {
                    bindings.push((*binding, Kind::Uniform, size))
                }
                _ => {}
            }
        }
        let (size, members) = push.unwrap_or_else(|| panic!("{k:?}: no push-constant block"));
        assert_eq!(size, std::mem::size_of::<Push>() as u32, "{k:?}: push-constant block size");
        // Member by member: offset and type (names are not kept in SPIR-V
        // without debug info, so order and offset identify them).
        let rust: Vec<_> = PUSH_MEMBERS.iter().map(|m| (m.offset as u32, m.scalar)).collect();
        assert_eq!(members, rust, "{k:?}: push-constant members (offset, type) against vk::layout::Push");
        bindings.sort_by_key(|b| b.0);
        let kinds: Vec<_> = bindings.iter().map(|b| (b.0, b.1)).collect();
        // Unused bindings are optimized out (K1/K2 need no rounding table);
        // the rest must be the Rust layout's.
        let rust: Vec<_> = BINDINGS.iter().map(|b| (b.binding, b.kind)).collect();
        assert!(kinds.iter().all(|b| rust.contains(b)), "{k:?}: descriptor bindings {kinds:?} vs {rust:?}");
        if *k == Kernel::Full {
            assert_eq!(kinds, [rust[1], rust[4]], "vk-full reads its tables and writes marks only");
        } else if *k != Kernel::Fast {
            assert!(kinds.starts_with(&rust[..2]), "{k:?}: cloud and marks bindings: {kinds:?}");
        }
        if *k == Kernel::Fast {
            assert!(kinds.contains(&rust[3]), "every vk-fast pass uses the scratch buffer: {kinds:?}");
        }
        if *k == Kernel::K3 {
            assert_eq!(kinds, rust[..3].to_vec(), "K3 uses cloud, marks and the rounding table");
            let rounding = bindings.iter().find(|b| b.0 == 2).unwrap().2;
            assert_eq!(rounding as usize, ROUNDING_ENTRIES * 4, "rounding table size");
        }
    }
}

/// The (offset, scalar type) of each member of a push-constant struct.
fn members(m: &naga::Module, ty: naga::Handle<naga::Type>) -> Vec<(u32, Scalar)> {
    let naga::TypeInner::Struct { members, .. } = &m.types[ty].inner else {
        panic!("the push-constant block is not a struct: {:?}", m.types[ty].inner)
    };
    members
        .iter()
        .map(|member| {
            let scalar = match m.types[member.ty].inner {
                naga::TypeInner::Scalar(naga::Scalar { kind: naga::ScalarKind::Uint, width: 4 }) => Scalar::U32,
                naga::TypeInner::Scalar(naga::Scalar { kind: naga::ScalarKind::Float, width: 4 }) => Scalar::F32,
                ref other => panic!("push-constant member at {}: unexpected type {other:?}", member.offset),
            };
            (member.offset, scalar)
        })
        .collect()
}

/// The generated header is what the shaders were compiled with: every
/// member, binding and scratch field by name.
#[test]
fn the_glsl_header_names_every_layout_field() {
    let header = obsdet::vk::layout::glsl_header();
    for m in PUSH_MEMBERS {
        let ty = if m.scalar == Scalar::U32 { "uint" } else { "float" };
        assert!(header.contains(&format!("    {ty} {};", m.name)), "{}", m.name);
    }
    for b in BINDINGS {
        assert!(header.contains(&format!("#define BINDING_{} {}\n", b.name, b.binding)), "{}", b.name);
    }
    for (name, value) in obsdet::vk::layout::scratch::FIELDS {
        assert!(header.contains(&format!("const uint {name} = {value}u;")), "{name}");
    }
    // No shader restates a scratch offset as a bare number.
    let glsl = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("glsl");
    for entry in std::fs::read_dir(glsl).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        for (i, line) in text.lines().enumerate() {
            let bare = line.match_indices("scratch[").any(|(at, _)| {
                let inside: String = line[at + 8..].chars().take_while(|&c| c != ']').collect();
                inside.split('+').any(|t| t.trim().trim_end_matches('u').parse::<u32>().is_ok())
            });
            assert!(!bare, "{}:{}: a bare scratch offset: {line}", path.display(), i + 1);
            assert!(!line.contains("binding = ") || line.contains("BINDING_"), "{}:{}: {line}", path.display(), i + 1);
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
