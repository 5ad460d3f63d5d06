//! Pours shared between runs. A direct shear pours (and, with the level fill, strikes) its
//! sample before the normal stress acts, so runs that differ only in that stress — the four
//! stresses of one seed in a Mohr–Coulomb sweep or a diagnosis — pour the same sample to the
//! bit. They pour it once: the first run saves its world and rig state the step its rig leaves
//! the pour phase (a [`checkpoint`](crate::checkpoint) without files), keyed by everything the
//! run was asked except the parameters that act only later (a calibrated material given as its
//! very number counts as the default, which builds the same table to the bit); a later run that finds its key
//! continues from there, exactly as `chufa resume` does, so its outputs are bit-identical to
//! pouring afresh (tested in `std-runner/tests/cli.rs`).
//!
//! The key also holds the build ([`crate::doe_cli::build_id`]): another build's pour is never
//! reused. A campaign store keeps its pours in `STORE/pours/`; `chufa run --pour-cache DIR`
//! names a folder; a sweep over normal stresses shares its pour in memory as well.

use crate::checkpoint::{self, Checkpoint, fnv1a64};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A saved pour: the run's key, the world and the rig's state, no files.
pub(crate) type Pour = Checkpoint<String, ()>;

/// Pours by key, in memory and, given a folder, on disk.
pub(crate) struct PourCache {
    dir: Option<PathBuf>,
    mem: Mutex<BTreeMap<String, Vec<u8>>>,
}

impl PourCache {
    /// A cache in memory, also kept in `dir` when given.
    pub(crate) fn new(dir: Option<&Path>) -> Self {
        PourCache {
            dir: dir.map(Path::to_path_buf),
            mem: Mutex::new(BTreeMap::new()),
        }
    }

    fn file(&self, key: &str) -> Option<PathBuf> {
        let name = format!("{:016x}.pour", fnv1a64(key.as_bytes()));
        self.dir.as_ref().map(|d| d.join(name))
    }

    /// The pour saved under `key`, if any. A file that does not decode, or that holds another
    /// key under the same hash, is no pour: the run pours afresh (and overwrites it).
    pub(crate) fn get(&self, key: &str) -> Option<Pour> {
        let bytes = match self.mem.lock().ok()?.get(key) {
            Some(b) => b.clone(),
            None => std::fs::read(self.file(key)?).ok()?,
        };
        checkpoint::decode::<String, ()>(&bytes)
            .ok()
            .filter(|p| p.run == key)
    }

    /// Save `pour` under its key (atomically on disk, so a run reading it concurrently sees a
    /// whole file or none).
    pub(crate) fn put(&self, pour: &Pour) -> std::io::Result<()> {
        let bytes = checkpoint::encode(pour)?;
        if let Some(path) = self.file(&pour.run) {
            if let Some(d) = path.parent() {
                std::fs::create_dir_all(d)?;
            }
            crate::files::write_atomic(&path, &bytes)?;
        }
        if let Ok(mut m) = self.mem.lock() {
            m.insert(pour.run.clone(), bytes);
        }
        Ok(())
    }
}
