//! The state a run starts from when its config names another run (`system.start_from`,
//! docs/config.md): the last frame of a run folder's `frames.parquet`, or of a frames file
//! of its own (a committed fixture), with the box of the run that wrote it.

use std::path::{Path, PathBuf};

use pairdrag_core::config::Recorded;
use pairdrag_core::StartFrame;

use crate::error::IoError;
use crate::reader::read_frames;
use crate::schema::FRAMES_FILE;

/// The last frame of a frames file, where it came from, and the box it lives in.
#[derive(Clone, Debug, PartialEq)]
pub struct LastFrame {
    /// The frames file read (`<folder>/frames.parquet` for a run folder).
    pub file: PathBuf,
    /// The frame's sample index and strain in the run that wrote it.
    pub sample: u64,
    pub strain: f64,
    /// Box, Lees–Edwards offset, positions and radii: what the new run starts from.
    pub start: StartFrame,
}

/// Reads the last frame of `path`, a run folder (its `frames.parquet`) or a frames file. The
/// box is that of the run config in the file's metadata: its `system.box` when it has one
/// (runs from `system.init` or `system.start_from`), else the generator's cubic box
/// L = (Σ π d_k³ / 6φ)^(1/3) over the frame's radii, as the run built it.
pub fn read_last_frame(path: &Path) -> Result<LastFrame, IoError> {
    let file = if path.is_dir() {
        let f = path.join(FRAMES_FILE);
        if !f.exists() {
            return Err(IoError::invalid(
                path,
                format!(
                    "no {FRAMES_FILE}: the run is not finished, or wrote no frames \
                     ([output] frames = false or run.frames_every = 0)"
                ),
            ));
        }
        f
    } else if path.exists() {
        path.to_path_buf()
    } else {
        return Err(IoError::invalid(path, "no such run folder or frames file"));
    };
    let mut last = None;
    for frame in read_frames(&file)? {
        last = Some(frame?);
    }
    let Some(last) = last else {
        return Err(IoError::invalid(&file, "holds no frame"));
    };
    let config_json = crate::reader::read_metadata_value(&file, "pairdrag.run_config")?
        .ok_or_else(|| {
            IoError::invalid(
                &file,
                "no pairdrag.run_config in the file metadata: the box is unknown",
            )
        })?;
    let Recorded(config) = serde_json::from_str(&config_json)
        .map_err(|e| IoError::invalid(&file, format!("pairdrag.run_config does not parse: {e}")))?;
    let frame = last.frame;
    let lengths = match config.system.box_lengths {
        Some(b) => b,
        None => [pairdrag_core::init::cubic_box_length_for(&frame.radii, config.system.phi); 3],
    };
    Ok(LastFrame {
        file,
        sample: last.sample,
        strain: last.strain,
        start: StartFrame {
            lengths,
            lees_edwards_offset: frame.lees_edwards_offset,
            positions: frame.positions,
            radii: frame.radii,
        },
    })
}
