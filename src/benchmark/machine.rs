//! What a benchmark ran on: the CPU, the cores, the instruction sets used, the build.

use crate::fluid::fast::SimdLevel;
use serde::Serialize;

/// The machine and the build.
#[derive(Clone, Debug, Serialize)]
pub struct Machine {
    /// CPU model (from `/proc/cpuinfo` where available).
    pub cpu: String,
    /// Logical CPUs available to this process.
    pub logical_cpus: usize,
    /// Physical memory in GiB (from `/proc/meminfo` where available).
    pub memory_gib: Option<f64>,
    /// Worker threads used.
    pub threads: usize,
    /// Instruction-set level the fast kernel chose at run time.
    pub fast_kernel_simd: String,
    /// The build.
    pub build: Build,
}

/// Build flags that affect speed.
#[derive(Clone, Debug, Serialize)]
pub struct Build {
    /// Crate version.
    pub version: &'static str,
    /// `release` or `debug` (debug assertions on).
    pub profile: &'static str,
    /// Target architecture and operating system.
    pub target: String,
    /// Instruction sets enabled at compile time for all code (the fast kernel adds its own
    /// per-function levels at run time).
    pub compile_time_features: Vec<&'static str>,
}

/// The first value of `key` in a `key : value` file such as `/proc/cpuinfo`.
fn proc_value(path: &str, key: &str) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .find(|l| l.split(':').next().is_some_and(|k| k.trim() == key))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
}

impl Machine {
    /// Describes this machine, running `threads` workers.
    pub fn detect(threads: usize) -> Self {
        let cpu = proc_value("/proc/cpuinfo", "model name").unwrap_or_else(|| "unknown".into());
        let memory_gib = proc_value("/proc/meminfo", "MemTotal").and_then(|v| {
            let kib: f64 = v.split_whitespace().next()?.parse().ok()?;
            Some(kib / (1024.0 * 1024.0))
        });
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
                features.push(name);
            }
        }
        Self {
            cpu,
            logical_cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
            memory_gib,
            threads,
            fast_kernel_simd: match SimdLevel::detect() {
                SimdLevel::Baseline => "baseline (no FMA)",
                SimdLevel::Avx2 => "avx2+fma, 4 lanes",
                SimdLevel::Avx512 => "avx512f+fma, 8 lanes",
            }
            .to_string(),
            build: Build {
                version: env!("CARGO_PKG_VERSION"),
                profile: if cfg!(debug_assertions) {
                    "debug"
                } else {
                    "release"
                },
                target: format!("{}-{}", std::env::consts::ARCH, std::env::consts::OS),
                compile_time_features: features,
            },
        }
    }
}
