//! Occupancy grids as ROS map_server and Nav2 load them: a YAML file
//! (`image`, `resolution`, `origin`, `negate`, `occupied_thresh`,
//! `free_thresh`, `mode`) and the PGM it names, written beside it with the
//! same stem. Pixels as map_saver writes them: 0 occupied, 254 free, 205
//! unknown; with `negate: 0` map_server reads p = (255 − v) / 255, occupied
//! above 0.65, free below 0.196.
use crate::error::{Error, Result};
use crate::obstacles::grid::{self, Grid};
use std::path::{Path, PathBuf};

/// map_server's `occupied_thresh`: a cell at least this dark is occupied.
pub const OCCUPIED_THRESH: f64 = 0.65;
/// map_server's `free_thresh`: a cell at most this dark is free.
pub const FREE_THRESH: f64 = 0.196;

/// The PGM value of a cell.
pub fn pixel(cell: i8) -> u8 {
    match cell {
        grid::OCCUPIED => 0,
        grid::FREE => 254,
        _ => 205,
    }
}

/// The PGM path of a map YAML: the same stem, `.pgm`.
pub fn image_path(yaml: &Path) -> PathBuf {
    yaml.with_extension("pgm")
}

/// Writes `yaml` and its PGM, each atomically.
pub fn write(yaml: &Path, g: &Grid) -> Result<()> {
    let pgm = image_path(yaml);
    let name = pgm
        .file_name()
        .ok_or_else(|| Error::param("grid", format!("{} has no file name", yaml.display())))?
        .to_string_lossy()
        .to_string();
    let mut bytes =
        format!("P5\n# obsdet occupancy grid, {} m cells\n{} {}\n255\n", g.resolution, g.width, g.height).into_bytes();
    bytes.extend(g.cells.iter().map(|&c| pixel(c)));
    super::atomic::write(&pgm, &bytes)?;
    let text = format!(
        "image: {name}\nmode: trinary\nresolution: {}\norigin: [{}, {}, {}]\nnegate: 0\noccupied_thresh: {OCCUPIED_THRESH}\nfree_thresh: {FREE_THRESH}\n",
        g.resolution, g.origin[0], g.origin[1], g.origin[2]
    );
    super::atomic::write(yaml, text.as_bytes())
}
