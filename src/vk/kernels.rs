//! The kernel catalogue: the paper's three kernels and vk-fast, each as its
//! passes (shader, SPIR-V, dispatch grid). Recording them into a frame's
//! command buffer is `record`'s.
use super::layout::TILE;

pub use crate::backend::Kernel;

/// What a pass's dispatch covers: one work-group per pixel (the paper's
/// kernels), or one invocation per tile, tile row or pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grid {
    /// One work-group a pixel (the paper's kernels).
    GroupPerPixel,
    /// One invocation a tile.
    PerTile,
    /// One invocation a tile row.
    PerTileRow,
    /// One invocation a pixel.
    PerPixel,
}

impl Grid {
    /// Work-groups to dispatch for a `width × height` image.
    pub fn groups(self, width: u32, height: u32, workgroup: u32) -> [u32; 3] {
        let (across, down) = (width.div_ceil(TILE), height.div_ceil(TILE));
        match self {
            Grid::GroupPerPixel => [width, height, 1],
            Grid::PerTile => [across.div_ceil(workgroup), down, 1],
            Grid::PerTileRow => [down.div_ceil(workgroup), 1, 1],
            Grid::PerPixel => [width.div_ceil(workgroup), height, 1],
        }
    }
}

// Every frame's stamps fit the profiler's query pool.
const _: () = {
    let mut i = 0;
    while i < Kernel::ALL.len() {
        assert!(Kernel::ALL[i].passes().len() <= super::profile::MAX_DISPATCHES);
        i += 1;
    }
};

/// One dispatch of a kernel: its shader (named after its glsl/ file), its
/// SPIR-V and its grid.
#[derive(Clone, Copy, Debug)]
pub struct Pass {
    /// Its shader's file stem in glsl/.
    pub name: &'static str,
    /// Its SPIR-V, compiled by build.rs.
    pub spirv: &'static [u32],
    /// What its dispatch covers.
    pub grid: Grid,
}

impl Kernel {
    /// Whether its shaders read the padded cloud (vk-full reads the grid
    /// tables the host writes instead).
    pub const fn reads_cloud(self) -> bool {
        !matches!(self, Kernel::Full)
    }

    /// The passes in dispatch order.
    pub const fn passes(self) -> &'static [Pass] {
        use crate::shaders::*;
        match self {
            Kernel::K1 => &[Pass { name: "k1_fixed", spirv: K1_FIXED, grid: Grid::GroupPerPixel }],
            Kernel::K2 => &[Pass { name: "k2_classes", spirv: K2_CLASSES, grid: Grid::GroupPerPixel }],
            Kernel::K3 => &[Pass { name: "k3_proper", spirv: K3_PROPER, grid: Grid::GroupPerPixel }],
            Kernel::Fast => &[
                Pass { name: "fast_tiles", spirv: FAST_TILES, grid: Grid::PerTile },
                Pass { name: "fast_rows", spirv: FAST_ROWS, grid: Grid::PerTileRow },
                Pass { name: "fast_up", spirv: FAST_UP, grid: Grid::PerPixel },
                Pass { name: "fast_down", spirv: FAST_DOWN, grid: Grid::PerPixel },
            ],
            // One invocation per valid point (at most one per pixel).
            Kernel::Full => &[Pass { name: "full_search", spirv: FULL_SEARCH, grid: Grid::PerPixel }],
        }
    }
}
