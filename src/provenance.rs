//! What produced a result and where: the crate version, the git revision and the build flags,
//! written beside every run's results and every benchmark report, and facts of the machine.

use serde::{Deserialize, Serialize};

/// The build of this binary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Build {
    /// Crate version.
    pub version: String,
    /// Git revision at build time (`-dirty` when tracked files had uncommitted changes).
    pub git_revision: String,
    /// `release` or `debug` (debug assertions on).
    pub profile: String,
    /// Optimisation level.
    pub opt_level: String,
    /// Target architecture and operating system.
    pub target: String,
    /// `RUSTFLAGS` of the build (empty by default).
    pub rustflags: String,
    /// Instruction sets enabled at compile time for all code (the fast kernel adds its own
    /// per-function levels at run time).
    pub compile_time_features: Vec<String>,
}

impl Build {
    /// This binary's build.
    pub fn current() -> Self {
        let mut features = Vec::new();
        for (on, name) in [
            (cfg!(target_feature = "sse2"), "sse2"),
            (cfg!(target_feature = "avx"), "avx"),
            (cfg!(target_feature = "avx2"), "avx2"),
            (cfg!(target_feature = "fma"), "fma"),
            (cfg!(target_feature = "avx512f"), "avx512f"),
            (cfg!(target_feature = "neon"), "neon"),
        ] {
            if on {
                features.push(name.to_string());
            }
        }
        Self {
            version: env!("CARGO_PKG_VERSION").to_string(),
            git_revision: env!("SEDLBM_GIT_REVISION").to_string(),
            profile: if cfg!(debug_assertions) {
                "debug"
            } else {
                "release"
            }
            .to_string(),
            opt_level: env!("SEDLBM_OPT_LEVEL").to_string(),
            target: format!("{}-{}", std::env::consts::ARCH, std::env::consts::OS),
            rustflags: env!("SEDLBM_RUSTFLAGS").to_string(),
            compile_time_features: features,
        }
    }
}

/// The first value of `key` in a `key : value` file such as `/proc/cpuinfo`.
pub fn proc_value(path: &str, key: &str) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .find(|l| l.split(':').next().is_some_and(|k| k.trim() == key))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
}

/// Memory available to a new run in bytes (`MemAvailable` of `/proc/meminfo`), where known.
pub fn available_memory_bytes() -> Option<f64> {
    let v = proc_value("/proc/meminfo", "MemAvailable")?;
    let kib: f64 = v.split_whitespace().next()?.parse().ok()?;
    Some(kib * 1024.0)
}
