//! The one source of every layout the shaders share with Rust: the
//! push-constant block, the descriptor bindings, vk-fast's tile side and the
//! fields of its scratch buffer. build.rs compiles this file into itself and
//! writes [`glsl_header`] to `$OUT_DIR/layout.glsl`, which `common.glsl`
//! includes; nothing in `glsl/` restates a number defined here.
//! `tests/shaders.rs` checks each push-constant member's offset and type
//! through naga against [`PUSH_MEMBERS`].
//!
//! Plain Rust only (no ash, no crate paths): build.rs includes it as is.
use std::fmt::Write as _;

/// A push-constant member's scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    /// `u32` / GLSL `uint`.
    U32,
    /// `f32` / GLSL `float`.
    F32,
}

impl Scalar {
    fn glsl(self) -> &'static str {
        match self {
            Scalar::U32 => "uint",
            Scalar::F32 => "float",
        }
    }
}

/// One member of the push-constant block: name, type, what it holds.
#[derive(Clone, Copy, Debug)]
pub struct Member {
    /// The field's name in Rust and in GLSL.
    pub name: &'static str,
    /// Its type.
    pub scalar: Scalar,
    /// Its byte offset in the block.
    pub offset: usize,
    /// One line for the generated header.
    pub doc: &'static str,
}

macro_rules! scalar {
    (u32) => {
        Scalar::U32
    };
    (f32) => {
        Scalar::F32
    };
}

/// Defines [`Push`] and [`PUSH_MEMBERS`] from one list, so the two cannot
/// drift apart.
macro_rules! push_block {
    ($($(#[doc = $doc:literal])+ $name:ident: $ty:ident,)+) => {
        /// The push-constant block every kernel reads (`pc` in GLSL).
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct Push {
            $($(#[doc = $doc])+ pub $name: $ty,)+
        }

        /// [`Push`]'s members in order, with their offsets.
        pub const PUSH_MEMBERS: &[Member] = &[
            $(Member {
                name: stringify!($name),
                scalar: scalar!($ty),
                offset: std::mem::offset_of!(Push, $name),
                doc: concat!($($doc),+),
            },)+
        ];
    };
}

push_block! {
    /// Image width.
    width: u32,
    /// Image height.
    height: u32,
    /// Padded row length, in floats.
    pitch: u32,
    /// Padding left and right of every row, in floats.
    pad_x: u32,
    /// Floats per coordinate plane (x, then y, then z).
    plane: u32,
    /// K = max(width, height): the cap of every window reach.
    cap: u32,
    /// K1's window side.
    fixed_size: u32,
    /// Padding rows above row 0 (windows never reach below).
    pad_top: u32,
    /// Window constant of o_lo (f·H_T).
    c_lo: f32,
    /// Window constant of o_hi (f·H_max).
    c_hi: f32,
    /// Window constant of the height, f·(H_max − H_T) (K2's classes).
    c_h: f32,
    /// Window constant of the width, 2f·cot θ_T·H_max (K2's classes).
    c_w: f32,
    /// Window constant of the half width a: c_w / 2.
    c_a: f32,
    /// H_T.
    ht: f32,
    /// H_max.
    hmax: f32,
    /// sin² θ_T.
    s2: f32,
    /// 1: planes 0-2 hold level-frame coordinates (NaN where invalid).
    level: u32,
    /// The plane of the camera-frame depth that sizes windows (2 or 3).
    zplane: u32,
    /// vk-full: the sorted valid points in the `full` buffer.
    full_count: u32,
    /// vk-full: the word where the cell records start.
    full_cells: u32,
    /// vk-full: the word where the candidate lists start.
    full_cands: u32,
}

/// Named `u32` constants of a buffer's layout, and `FIELDS`: each with the
/// name the generated header gives it (`prefix` + the constant's name), so
/// the two lists cannot drift apart.
macro_rules! fields {
    (prefix $prefix:literal; $($(#[doc = $doc:literal])+ $name:ident = $value:literal;)+) => {
        $($(#[doc = $doc])+ pub const $name: u32 = $value;)+

        /// The fields, as the generated header names them.
        pub const FIELDS: &[(&str, u32)] = &[$((concat!($prefix, stringify!($name)), $name),)+];
    };
}

/// What a descriptor binding holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A storage buffer.
    Storage,
    /// A uniform buffer.
    Uniform,
}

/// One binding of descriptor set 0.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    /// Its GLSL macro, `BINDING_<NAME>`.
    pub name: &'static str,
    /// Its number in set 0.
    pub binding: u32,
    /// Storage or uniform.
    pub kind: Kind,
}

/// The padded planes of the cloud (`cloud[]`).
pub const CLOUD: Binding = Binding { name: "CLOUD", binding: 0, kind: Kind::Storage };
/// One byte a pixel, four to a word (`marks[]`).
pub const MARKS: Binding = Binding { name: "MARKS", binding: 1, kind: Kind::Storage };
/// K3's rounding table (`row_step[]`).
pub const ROUNDING: Binding = Binding { name: "ROUNDING", binding: 2, kind: Kind::Uniform };
/// vk-fast's scratch words (`scratch[]`).
pub const SCRATCH: Binding = Binding { name: "SCRATCH", binding: 3, kind: Kind::Storage };
/// vk-full's grid tables (`full[]`, layout in [`full`]).
pub const FULL: Binding = Binding { name: "FULL", binding: 4, kind: Kind::Storage };
/// Set 0 in binding order.
pub const BINDINGS: [Binding; 5] = [CLOUD, MARKS, ROUNDING, SCRATCH, FULL];

/// Entries of the rounding table (`uvec4 row_step[8]`).
pub const ROUNDING_ENTRIES: usize = 32;

/// vk-fast's tile side, in pixels.
pub const TILE: u32 = 8;

/// vk-fast's scratch buffer, in 32-bit words: per pixel a record of
/// `PIXEL_*` words, then per tile one of `TILE_*` words (row-major,
/// ceil(W/TILE) across), then per tile row one of `ROW_*` words.
pub mod scratch {
    fields! {
        prefix "";
        /// The pixel's o_lo (an invalid pixel has o_lo = 1 > o_hi = 0).
        PIXEL_O_LO = 0;
        /// The pixel's o_hi.
        PIXEL_O_HI = 1;
        /// The pixel's half width a.
        PIXEL_A = 2;
        /// Words per pixel.
        PIXEL_WORDS = 3;
        /// The tile's box of valid points: lowest x, y, z (float bits).
        TILE_LO_X = 0;
        /// See [`TILE_LO_X`].
        TILE_LO_Y = 1;
        /// See [`TILE_LO_X`].
        TILE_LO_Z = 2;
        /// The tile's box: highest x, y, z (float bits).
        TILE_HI_X = 3;
        /// See [`TILE_HI_X`].
        TILE_HI_Y = 4;
        /// See [`TILE_HI_X`].
        TILE_HI_Z = 5;
        /// The least o_lo of its valid pixels.
        TILE_O_LO = 6;
        /// The greatest o_hi.
        TILE_O_HI = 7;
        /// The greatest a.
        TILE_A = 8;
        /// How many valid pixels it has.
        TILE_COUNT = 9;
        /// Words per tile (two unused: 16-byte records).
        TILE_WORDS = 12;
        /// The tile row's greatest o_hi.
        ROW_O_HI = 0;
        /// The tile row's greatest a.
        ROW_A = 1;
        /// Words per tile row.
        ROW_WORDS = 2;
    }
}

/// vk-full's tables in the `full` buffer, in 32-bit words: `full_count`
/// point records, then one cell word per point (its cell), then from
/// `full_cells` one record per filled cell, then from `full_cands` the
/// candidate cells of every cell (indices of cell records), then the leaf
/// records (each cell's in one run, found from the cell record).
pub mod full {
    fields! {
        prefix "FULL_";
        /// Words per point: x, y, z (float bits), its pixel.
        POINT_WORDS = 4;
        /// The point's pixel.
        POINT_PIXEL = 3;
        /// The cell's first point.
        CELL_START = 0;
        /// Its points.
        CELL_COUNT = 1;
        /// Its first candidate in the candidate lists.
        CELL_CANDS = 2;
        /// Its candidates.
        CELL_CAND_COUNT = 3;
        /// Its tight box: lowest x (float bits; y, z follow).
        CELL_LO = 4;
        /// Its tight box: highest x (float bits; y, z follow).
        CELL_HI = 7;
        /// The word offset of its first leaf record in the buffer.
        CELL_LEAF = 10;
        /// Its leaves.
        CELL_LEAF_COUNT = 11;
        /// Words per cell.
        CELL_WORDS = 12;
        /// The leaf's first point.
        LEAF_START = 0;
        /// Its points.
        LEAF_COUNT = 1;
        /// Its tight box: lowest x (float bits; y, z follow).
        LEAF_LO = 2;
        /// Its tight box: highest x (float bits; y, z follow).
        LEAF_HI = 5;
        /// Words per leaf.
        LEAF_WORDS = 8;
    }
}

/// Bytes of vk-fast's scratch buffer for a `width × height` image.
pub fn scratch_bytes(width: u32, height: u32) -> u64 {
    let (w, h) = (width as u64, height as u64);
    let (across, down) = (w.div_ceil(TILE as u64), h.div_ceil(TILE as u64));
    let words = scratch::PIXEL_WORDS as u64 * w * h
        + scratch::TILE_WORDS as u64 * across * down
        + scratch::ROW_WORDS as u64 * down;
    4 * words
}

/// Bytes of the mark buffer: one per pixel, in whole words.
pub fn mark_bytes(width: u32, height: u32) -> u64 {
    (width as u64 * height as u64).div_ceil(4) * 4
}

/// The GLSL text of everything above: `BINDING_*` macros (layout
/// qualifiers need literals), the push-constant block as `pc`, `TILE`,
/// `ROUNDING_ENTRIES` and the scratch fields as `const uint`.
pub fn glsl_header() -> String {
    let mut g = String::from("// Generated by build.rs from src/vk/layout.rs: edit that file, not this one.\n");
    for b in BINDINGS {
        writeln!(g, "#define BINDING_{} {}", b.name, b.binding).unwrap();
    }
    g.push_str("\nlayout(push_constant) uniform Push {\n");
    for m in PUSH_MEMBERS {
        writeln!(g, "    {} {}; // {}", m.scalar.glsl(), m.name, m.doc.trim()).unwrap();
    }
    g.push_str("} pc;\n\n");
    writeln!(g, "const uint TILE = {TILE}u;").unwrap();
    writeln!(g, "const uint ROUNDING_ENTRIES = {ROUNDING_ENTRIES}u;").unwrap();
    for (name, value) in scratch::FIELDS.iter().chain(full::FIELDS) {
        writeln!(g, "const uint {name} = {value}u;").unwrap();
    }
    g
}
