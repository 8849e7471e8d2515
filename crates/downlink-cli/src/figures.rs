//! Writing the figures the library draws (`downlink::plot::draw_simulation`, `draw_sweep`) from
//! the data files a run writes, so that `downlink plot FILE` redraws any of them.

use anyhow::Result;
use downlink::io::{write_atomic, write_set};
pub use downlink::plan::SimulationRecord;
pub use downlink::plot::{draw_simulation, draw_sweep, pair, Files};
use std::path::{Path, PathBuf};

/// Writes `files` into `dir` each atomically, one after another (`plot`, which may write into
/// the folder of its own input).
pub fn write_each(dir: &Path, files: &Files) -> Result<Vec<PathBuf>> {
    files
        .iter()
        .map(|(name, bytes)| {
            let path = dir.join(name);
            write_atomic(&path, bytes)?;
            Ok(path)
        })
        .collect()
}

/// Writes `files` into `dir` as one set ([`write_set`]): a reader sees the old set or the new
/// one, never a mixture.
pub fn write_all(dir: &Path, files: &Files) -> Result<Vec<PathBuf>> {
    let refs: Vec<(&str, &[u8])> = files.iter().map(|(n, b)| (n.as_str(), b.as_slice())).collect();
    write_set(dir, &refs)?;
    Ok(files.iter().map(|(n, _)| dir.join(n)).collect())
}
