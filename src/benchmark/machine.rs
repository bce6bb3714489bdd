//! What a benchmark ran on: the CPU, the cores, the instruction sets used, the build.

use crate::fluid::fast::SimdLevel;
use crate::provenance::{proc_value, Build};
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

impl Machine {
    /// Describes this machine, running `threads` workers.
    pub fn detect(threads: usize) -> Self {
        let cpu = proc_value("/proc/cpuinfo", "model name").unwrap_or_else(|| "unknown".into());
        let memory_gib = proc_value("/proc/meminfo", "MemTotal").and_then(|v| {
            let kib: f64 = v.split_whitespace().next()?.parse().ok()?;
            Some(kib / (1024.0 * 1024.0))
        });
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
            build: Build::current(),
        }
    }
}
