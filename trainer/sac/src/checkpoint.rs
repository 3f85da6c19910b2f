//! Checkpoints: the whole [`Trainer`] (networks, optimiser states, temperature, replay buffer,
//! RNG state, episode bookkeeping) in one file, written atomically (temporary file + rename).

use crate::training::Trainer;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"SACCKPT1";

/// Why a checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// File system.
    #[error("checkpoint {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not a checkpoint of this version, or damaged.
    #[error("checkpoint {path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The cause.
        reason: String,
    },
}

fn bincode_config() -> impl bincode::config::Config {
    bincode::config::standard().with_fixed_int_encoding()
}

impl Trainer {
    /// Writes the checkpoint to `path` atomically: a reader sees the old file or the new one.
    pub fn save(&self, path: &Path) -> Result<(), CheckpointError> {
        let io = |source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        };
        let body = bincode::serde::encode_to_vec(self, bincode_config()).map_err(|e| {
            CheckpointError::Format {
                path: path.to_path_buf(),
                reason: e.to_string(),
            }
        })?;
        let tmp = path.with_extension("tmp");
        let mut file = fs::File::create(&tmp).map_err(io)?;
        file.write_all(MAGIC).map_err(io)?;
        file.write_all(&body).map_err(io)?;
        file.sync_all().map_err(io)?;
        fs::rename(&tmp, path).map_err(io)
    }

    /// Reads a checkpoint written by [`Trainer::save`].
    pub fn load(path: &Path) -> Result<Trainer, CheckpointError> {
        let bytes = fs::read(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let format = |reason: String| CheckpointError::Format {
            path: path.to_path_buf(),
            reason,
        };
        let body = bytes
            .strip_prefix(MAGIC)
            .ok_or_else(|| format("not a SAC checkpoint (bad magic)".into()))?;
        let (trainer, read): (Trainer, usize) =
            bincode::serde::decode_from_slice(body, bincode_config())
                .map_err(|e| format(e.to_string()))?;
        if read != body.len() {
            return Err(format(format!("{} trailing bytes", body.len() - read)));
        }
        Ok(trainer.after_load())
    }
}
