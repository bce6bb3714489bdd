//! Checkpoint files: the complete state of a run, written atomically.
//!
//! Layout (all integers and doubles little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `SEDLBMCK` |
//! | 4 | format version ([`FORMAT`]) |
//! | 8 | length `H` of the header |
//! | H | header, JSON ([`Header`]): crate version, case fingerprint, time, array names and lengths |
//! | 8·Σ len | the arrays of the header, in its order, as doubles |
//! | 4·N_p | particle ids |
//! | 8 | FNV-1a hash of every byte before it |
//!
//! Doubles are stored as their bits, so a restored run continues bit for bit. The hash finds a
//! torn or corrupted file; the version and the fingerprint of the case's physics and numerics
//! find a checkpoint of another build or another case.

use super::atomic;
use crate::coupling::fingerprint::Fnv1a;
use crate::coupling::saved_state::SavedState;
use crate::statistics::Snapshot;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// File name of the checkpoint inside a run folder.
pub const FILE_NAME: &str = "checkpoint.bin";
/// Format version of the layout above.
pub const FORMAT: u32 = 1;
const MAGIC: &[u8; 8] = b"SEDLBMCK";
/// Prefix of the arrays that hold statistics accumulators.
const ACCUMULATOR: &str = "accumulator/";

/// What a checkpoint holds besides the arrays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Crate version that wrote it.
    pub version: String,
    /// Git revision that wrote it.
    pub git_revision: String,
    /// FNV-1a hash (hex) of [`crate::cases::file::CaseFile::physics_fingerprint`].
    pub case_hash: String,
    /// Completed steps.
    pub time: u64,
    /// Populations in the swapped AA layout.
    pub swapped: bool,
    /// Bits of the uniform force density.
    pub uniform_bits: [u64; 3],
    /// Names and lengths of the arrays, in file order.
    pub arrays: Vec<(String, usize)>,
    /// Number of particle ids.
    pub particles: usize,
    /// Number of time-series samples taken (stored as the array `samples`).
    pub samples: usize,
    /// Seed of the initial placement (the run draws no random numbers after it).
    pub seed: u64,
}

/// A checkpoint: the coupled state and the run's accumulators.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Coupled state.
    pub state: SavedState,
    /// The time series so far (averages and their errors are formed from it).
    pub samples: Vec<Snapshot>,
    /// Further statistics accumulators (e.g. correlation sums), by name.
    pub accumulators: Vec<(String, Vec<f64>)>,
    /// Fingerprint hash of the case.
    pub case_hash: String,
    /// Seed of the placement.
    pub seed: u64,
}

/// Why a checkpoint cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading failed.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// Not a checkpoint, torn, corrupt, or of another version or case.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// The hash (hex) that identifies a case in checkpoints.
pub fn case_hash(fingerprint: &str) -> String {
    let mut h = Fnv1a::default();
    h.bytes(fingerprint.as_bytes());
    format!("{:016x}", h.finish())
}

const SNAPSHOT_WORDS: usize = 11;

fn snapshot_words(s: &Snapshot) -> [f64; SNAPSHOT_WORDS] {
    [
        s.step as f64,
        s.v_par,
        s.v_perp,
        s.dv_par,
        s.dv_perp,
        s.frame[0],
        s.frame[1],
        s.frame[2],
        s.fluid_momentum,
        s.particle_momentum,
        s.mass,
    ]
}

fn snapshot_from(w: &[f64]) -> Snapshot {
    Snapshot {
        step: w[0] as u64,
        v_par: w[1],
        v_perp: w[2],
        dv_par: w[3],
        dv_perp: w[4],
        frame: [w[5], w[6], w[7]],
        fluid_momentum: w[8],
        particle_momentum: w[9],
        mass: w[10],
    }
}

/// A writer that hashes what passes through it.
struct Hashing<'a, W: Write> {
    inner: &'a mut W,
    hash: Fnv1a,
}

impl<W: Write> Write for Hashing<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.bytes(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Checkpoint {
    /// Writes the checkpoint atomically to `path`.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let build = crate::provenance::Build::current();
        let samples: Vec<f64> = self.samples.iter().flat_map(snapshot_words).collect();
        let mut arrays: Vec<(&str, &[f64])> = self
            .state
            .arrays
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_slice()))
            .collect();
        arrays.push(("samples", &samples));
        let accumulators: Vec<(String, &[f64])> = self
            .accumulators
            .iter()
            .map(|(k, v)| (format!("{ACCUMULATOR}{k}"), v.as_slice()))
            .collect();
        arrays.extend(accumulators.iter().map(|(k, v)| (k.as_str(), *v)));
        let header = Header {
            version: build.version,
            git_revision: build.git_revision,
            case_hash: self.case_hash.clone(),
            time: self.state.time,
            swapped: self.state.swapped,
            uniform_bits: self.state.uniform.map(f64::to_bits),
            arrays: arrays
                .iter()
                .map(|(k, v)| (k.to_string(), v.len()))
                .collect(),
            particles: self.state.ids.len(),
            samples: self.samples.len(),
            seed: self.seed,
        };
        let header = serde_json::to_vec(&header).expect("serialise");
        atomic::write_with(path, |out| {
            let mut w = Hashing {
                inner: out,
                hash: Fnv1a::default(),
            };
            w.write_all(MAGIC)?;
            w.write_all(&FORMAT.to_le_bytes())?;
            w.write_all(&(header.len() as u64).to_le_bytes())?;
            w.write_all(&header)?;
            let mut buf = Vec::with_capacity(1 << 16);
            for (_, data) in &arrays {
                for chunk in data.chunks(8192) {
                    buf.clear();
                    for v in chunk {
                        buf.extend_from_slice(&v.to_le_bytes());
                    }
                    w.write_all(&buf)?;
                }
            }
            buf.clear();
            for id in &self.state.ids {
                buf.extend_from_slice(&id.to_le_bytes());
            }
            w.write_all(&buf)?;
            let hash = w.hash.finish();
            out.write_all(&hash.to_le_bytes())
        })
    }

    /// Reads a checkpoint, checking its integrity, version and (if given) case.
    pub fn read(path: &Path, expected_case: Option<&str>) -> Result<Self, CheckpointError> {
        let name = path.display().to_string();
        let invalid = |message: String| CheckpointError::Invalid {
            path: name.clone(),
            message,
        };
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
            path: name.clone(),
            source,
        })?;
        if bytes.len() < 28 || &bytes[..8] != MAGIC {
            return Err(invalid("not a sedlbm checkpoint".into()));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let mut h = Fnv1a::default();
        h.bytes(body);
        if h.finish().to_le_bytes() != tail {
            return Err(invalid(
                "the checkpoint is torn or corrupted (its checksum does not match)".into(),
            ));
        }
        let format = u32::from_le_bytes(body[8..12].try_into().expect("4 bytes"));
        if format != FORMAT {
            return Err(invalid(format!(
                "checkpoint format {format}, this build reads format {FORMAT}"
            )));
        }
        let hlen = u64::from_le_bytes(body[12..20].try_into().expect("8 bytes")) as usize;
        let header_bytes = body
            .get(20..20usize.saturating_add(hlen))
            .ok_or_else(|| invalid("truncated header".into()))?;
        let header: Header = serde_json::from_slice(header_bytes)
            .map_err(|e| invalid(format!("unreadable header: {e}")))?;
        let ours = env!("CARGO_PKG_VERSION");
        if header.version != ours {
            return Err(invalid(format!(
                "written by sedlbm {} (revision {}), this is sedlbm {ours}: a checkpoint is only resumed by the version that wrote it",
                header.version, header.git_revision
            )));
        }
        if let Some(expected) = expected_case {
            if header.case_hash != expected {
                return Err(invalid(format!(
                    "written for another case (fingerprint {}, this case {expected}): the physics or numerics of the case file differ",
                    header.case_hash
                )));
            }
        }
        let mut at = 20 + hlen;
        let mut take = |n: usize| -> Result<&[u8], CheckpointError> {
            let s = body
                .get(at..at.saturating_add(n))
                .ok_or_else(|| invalid("truncated data".into()))?;
            at += n;
            Ok(s)
        };
        let mut arrays = Vec::with_capacity(header.arrays.len());
        let mut samples = Vec::new();
        let mut accumulators = Vec::new();
        for (key, len) in &header.arrays {
            let raw = take(len.saturating_mul(8))?;
            let data: Vec<f64> = raw
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect();
            if key == "samples" {
                samples = data
                    .chunks_exact(SNAPSHOT_WORDS)
                    .map(snapshot_from)
                    .collect();
            } else if let Some(name) = key.strip_prefix(ACCUMULATOR) {
                accumulators.push((name.to_string(), data));
            } else {
                arrays.push((key.clone(), data));
            }
        }
        let ids: Vec<u32> = take(header.particles.saturating_mul(4))?
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        if at != body.len() || samples.len() != header.samples {
            return Err(invalid("inconsistent lengths".into()));
        }
        Ok(Self {
            state: SavedState {
                time: header.time,
                swapped: header.swapped,
                uniform: header.uniform_bits.map(f64::from_bits),
                arrays,
                ids,
            },
            samples,
            accumulators,
            case_hash: header.case_hash,
            seed: header.seed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        Checkpoint {
            state: SavedState {
                time: 42,
                swapped: true,
                uniform: [1e-300, -0.0, f64::MIN_POSITIVE],
                arrays: vec![("a".into(), vec![1.0, 0.1, -3e-17]), ("b".into(), vec![])],
                ids: vec![3, 1, 2],
            },
            samples: vec![Snapshot {
                step: 40,
                v_par: 0.3,
                v_perp: 1e-9,
                dv_par: 0.2,
                dv_perp: 0.1,
                frame: [0.0, 1.0, 2.0],
                fluid_momentum: 5.0,
                particle_momentum: -5.0,
                mass: 1000.0,
            }],
            accumulators: vec![("sums".into(), vec![1.5, 2.0])],
            case_hash: case_hash("x"),
            seed: 7,
        }
    }

    #[test]
    fn round_trip_is_exact_and_damage_is_found() {
        let dir = std::env::temp_dir().join(format!("sedlbm-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(FILE_NAME);
        let c = sample();
        c.write(&path).unwrap();
        let back = Checkpoint::read(&path, Some(&case_hash("x"))).unwrap();
        assert_eq!(back, c);
        let err = Checkpoint::read(&path, Some(&case_hash("y"))).unwrap_err();
        assert!(err.to_string().contains("another case"), "{err}");
        let mut bytes = std::fs::read(&path).unwrap();
        let mid = bytes.len() / 2;
        bytes[mid] ^= 1;
        std::fs::write(&path, &bytes).unwrap();
        let err = Checkpoint::read(&path, None).unwrap_err();
        assert!(err.to_string().contains("checksum"), "{err}");
        std::fs::write(&path, &bytes[..mid]).unwrap();
        assert!(Checkpoint::read(&path, None).is_err());
        // another version, with a valid checksum
        c.write(&path).unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        let ours = format!("\"version\":\"{}\"", env!("CARGO_PKG_VERSION"));
        let at = bytes
            .windows(ours.len())
            .position(|w| w == ours.as_bytes())
            .unwrap();
        let other = format!("\"version\":\"{}\"", "9".repeat(ours.len() - 12));
        bytes[at..at + ours.len()].copy_from_slice(other.as_bytes());
        let body = bytes.len() - 8;
        let mut h = Fnv1a::default();
        h.bytes(&bytes[..body]);
        bytes[body..].copy_from_slice(&h.finish().to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();
        let err = Checkpoint::read(&path, None).unwrap_err();
        assert!(
            err.to_string()
                .contains("only resumed by the version that wrote it"),
            "{err}"
        );
        std::fs::write(&path, b"hello").unwrap();
        let err = Checkpoint::read(&path, None).unwrap_err();
        assert!(err.to_string().contains("not a sedlbm checkpoint"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
