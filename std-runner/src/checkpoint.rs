//! Checkpoints: the full state of a run in one file, `DIR/checkpoint.bin`, so that `chufa resume`
//! finishes it with outputs bit-identical to an uninterrupted run.
//!
//! Layout: 8-byte magic `CHUFACK\0`, format version (u32 LE), payload length (u64 LE), FNV-1a 64
//! checksum of the payload (u64 LE), then the payload (postcard): what the run was asked to do, the
//! world (configuration, materials, bodies with their spheres bit for bit, walls, contact
//! histories, clock), the rig's phase state and the series and frames written so far. The pair
//! list is not stored: it is rebuilt on resume, which never changes a result (the core sums forces
//! in an order that does not depend on when the list was built).

use crate::files::write_atomic;
use crate::storage::{Capacity, HeapStorage};
use chufa_core::{Body, History, MaterialTable, Rig, Sphere, Wall, World, WorldConfig};
use serde::{Deserialize, Serialize, de::DeserializeOwned};
use std::path::Path;

/// File magic.
pub const MAGIC: &[u8; 8] = b"CHUFACK\0";
/// Format version; files of another version are refused. 2: direct shear switches to its own
/// time step when shearing starts, so a version-1 file taken before that would resume at the
/// pouring step and one taken after at the old shear step. 3: direct shear's state holds the
/// level fill's strike (a version-2 state is two values short). 4: the request holds when
/// output is written as steps or simulated seconds (`output::Every`), not as two step counts.
/// 5: the pile's and bulk density's states hold the mass poured over the box (and the pile's
/// the mass struck off), for `struck_mass_g`. 6: both also hold how many settling phases
/// timed out (`phases_timed_out`). 7: both also hold their top-ups and the seeds these added.
/// 8: direct shear loads at its shear step, so a version-7 file taken while loading would go
/// on at the pouring step. 9: the direct shear's state holds its load's creep dose and time.
pub const FORMAT_VERSION: u32 = 9;
const HEADER: usize = 8 + 4 + 8 + 8;

/// Everything a world holds that a resume needs.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct WorldState {
    config: WorldConfig,
    materials: MaterialTable,
    bodies: Vec<(Body, Vec<Sphere>)>,
    walls: Vec<Wall>,
    pairs: Vec<(u32, u32, History)>,
    wall_pairs: Vec<(u32, u16, History)>,
    time: f64,
    steps: u64,
}

impl WorldState {
    /// Capture `world`.
    pub fn capture(world: &World<'_>) -> Self {
        WorldState {
            config: *world.config(),
            materials: world.materials().clone(),
            bodies: (0..world.bodies().len())
                .map(|b| (world.bodies()[b], world.body_spheres(b).to_vec()))
                .collect(),
            walls: world.walls().to_vec(),
            pairs: world.contact_histories().collect(),
            wall_pairs: world.wall_contact_histories().collect(),
            time: world.time(),
            steps: world.step_count(),
        }
    }

    /// Bodies and spheres it holds.
    pub fn capacity(&self) -> (usize, usize) {
        (
            self.bodies.len(),
            self.bodies.iter().map(|(_, s)| s.len()).sum(),
        )
    }

    /// Rebuild the world in `storage` (sized by [`WorldState::capacity`]) for a model of reach
    /// `range`.
    pub fn restore<'a>(
        &self,
        storage: &'a mut HeapStorage,
        range: f64,
    ) -> Result<World<'a>, String> {
        let mut w = World::new(storage.buffers(), self.config, self.materials.clone())
            .map_err(|e| e.to_string())?;
        for (b, s) in &self.bodies {
            w.restore_body(*b, s).map_err(|e| e.to_string())?;
        }
        for wall in &self.walls {
            w.add_wall(*wall).map_err(|e| e.to_string())?;
        }
        w.set_clock(self.time, self.steps);
        w.restore_histories(
            self.pairs.iter().copied(),
            self.wall_pairs.iter().copied(),
            range,
        )
        .map_err(|e| e.to_string())?;
        Ok(w)
    }

    /// Storage for restoring.
    pub fn storage(&self) -> HeapStorage {
        let (b, s) = self.capacity();
        HeapStorage::new(Capacity::for_particles(b, s))
    }
}

/// A checkpoint: the run's request `R`, the world, the rig's phase and the files' state `F`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Checkpoint<R, F> {
    /// chufa version that wrote it.
    pub chufa_version: String,
    /// What the run was asked to do.
    pub run: R,
    /// The world.
    pub world: WorldState,
    /// The rig's phase state ([`chufa_core::Rig::save_state`]).
    pub rig_state: Vec<f64>,
    /// Series and frames collected so far.
    pub files: F,
}

impl<R, F> Checkpoint<R, F> {
    /// The checkpoint of `world` and `rig` as they stand, for the request `run` and the files'
    /// state `files`.
    pub fn capture<G: Rig + ?Sized>(run: R, world: &World<'_>, rig: &G, files: F) -> Self {
        let mut state = [0.0; chufa_core::MAX_RIG_STATE];
        let n = rig.save_state(&mut state);
        Checkpoint {
            chufa_version: env!("CARGO_PKG_VERSION").to_string(),
            run,
            world: WorldState::capture(world),
            rig_state: state[..n].to_vec(),
            files,
        }
    }
}

/// Why a checkpoint cannot be read.
#[derive(Debug, PartialEq)]
pub enum CheckpointError {
    /// The file could not be read.
    Io(String),
    /// Not a chufa checkpoint (wrong magic).
    NotACheckpoint,
    /// Written by an incompatible format version.
    Version {
        /// Version in the file.
        found: u32,
        /// Version this chufa reads.
        expected: u32,
    },
    /// Shorter than the header itself.
    TruncatedHeader {
        /// Bytes present.
        found: u64,
    },
    /// Shorter than its header says.
    Truncated {
        /// Bytes the header announces.
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// The checksum does not match: the file is corrupted.
    Checksum,
    /// The payload does not decode.
    Decode(String),
}

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckpointError::Io(e) => write!(f, "cannot read the checkpoint: {e}"),
            CheckpointError::NotACheckpoint => write!(f, "not a chufa checkpoint (bad magic)"),
            CheckpointError::Version { found, expected } => write!(
                f,
                "checkpoint format version {found}; this chufa reads version {expected}"
            ),
            CheckpointError::Truncated { expected, found } => write!(
                f,
                "checkpoint truncated: payload of {expected} bytes announced, {found} present"
            ),
            CheckpointError::TruncatedHeader { found } => {
                write!(
                    f,
                    "checkpoint truncated: {found} bytes, shorter than its {HEADER}-byte header"
                )
            }
            CheckpointError::Checksum => write!(f, "checkpoint corrupted: checksum mismatch"),
            CheckpointError::Decode(e) => write!(f, "checkpoint does not decode: {e}"),
        }
    }
}

/// FNV-1a, 64 bits: the checksum of a checkpoint and the hash of a campaign's case files.
pub(crate) fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Write `ck` to `path` atomically.
pub fn write<R: Serialize, F: Serialize>(
    path: &Path,
    ck: &Checkpoint<R, F>,
) -> std::io::Result<()> {
    write_atomic(path, &encode(ck)?)
}

/// `ck` as the bytes of a checkpoint file.
pub fn encode<R: Serialize, F: Serialize>(ck: &Checkpoint<R, F>) -> std::io::Result<Vec<u8>> {
    let payload = postcard::to_allocvec(ck).map_err(std::io::Error::other)?;
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a64(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Read and verify a checkpoint.
pub fn read<R: DeserializeOwned, F: DeserializeOwned>(
    path: &Path,
) -> Result<Checkpoint<R, F>, CheckpointError> {
    let bytes =
        std::fs::read(path).map_err(|e| CheckpointError::Io(format!("{}: {e}", path.display())))?;
    decode(&bytes)
}

/// Verify and decode the bytes of a checkpoint file.
pub fn decode<R: DeserializeOwned, F: DeserializeOwned>(
    bytes: &[u8],
) -> Result<Checkpoint<R, F>, CheckpointError> {
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err(CheckpointError::NotACheckpoint);
    }
    if bytes.len() < HEADER {
        return Err(CheckpointError::TruncatedHeader {
            found: bytes.len() as u64,
        });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(CheckpointError::Version {
            found: version,
            expected: FORMAT_VERSION,
        });
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let sum = u64::from_le_bytes(bytes[20..28].try_into().expect("8 bytes"));
    let payload = &bytes[HEADER..];
    if (payload.len() as u64) < len {
        return Err(CheckpointError::Truncated {
            expected: len,
            found: payload.len() as u64,
        });
    }
    if payload.len() as u64 > len {
        return Err(CheckpointError::Decode(format!(
            "{} bytes after the announced payload",
            payload.len() as u64 - len
        )));
    }
    if fnv1a64(payload) != sum {
        return Err(CheckpointError::Checksum);
    }
    postcard::from_bytes(payload).map_err(|e| CheckpointError::Decode(e.to_string()))
}
