//! `statistics/*`: the estimators of `src/statistics` against exact results.
//!
//! * `block_average/{white|ar1}`: 2¹⁶ samples of an AR(1) series with unit variance and
//!   coefficient a (a = 0: white noise). Exact: integral correlation time `(1 + a)/(2(1 − a))`
//!   samples, and the standard error that block averaging estimates at block length b,
//!   `SE_b² = [(1 + a)/(1 − a) − 2a(1 − a^b)/(b(1 − a)²)]/N` (the variance of a block mean of
//!   an AR(1) series: below the asymptotic `(1 + a)/((1 − a)N)` by the correlations the blocks
//!   cut). Tolerances are three standard deviations of each estimator: `SE_b/√(2(n_b − 1))`
//!   for the block estimate with `n_b` blocks, `τ √(2(2M + 1)/N)` (Sokal's variance of the
//!   windowed sum, M the estimator's own window) for the correlation time. The block
//!   analysis must also find its plateau (`converged`), within 64 correlation times, so that a
//!   failing detector cannot widen its own tolerance by falling back to the last level; and
//!   not too early: at the chosen block the exact `SE_b` must be at least 95% of the
//!   asymptotic SE (`bias`; 5% is about twice the relative spread of a block estimate with
//!   the thousand blocks of this series, the resolution of a plateau test).
//! * `correlation/cosine`: particles on every cell centre of a 16³ box with
//!   `δV_∥ = cos(2π z/L)`: the vertical correlation is exactly `cos(2π r/L)` (first zero at
//!   `L/4` = 4 spacings), the horizontal one exactly 1.

use crate::statistics::correlation::{cell_means, correlation_sums, first_zero, normalised};
use crate::statistics::series::{ar1_series, block_average};
use crate::verification::{Case, Row, Suite};

const N: usize = 1 << 16;

fn series_rows(name: &str, a: f64, seed: u64) -> Vec<Row> {
    let x = ar1_series(a, N, seed);
    let est = block_average(&x);
    let tau = (1.0 + a) / (2.0 * (1.0 - a));
    let b = est.block as f64;
    let se_b = (((1.0 + a) / (1.0 - a) - 2.0 * a * (1.0 - a.powf(b)) / (b * (1.0 - a).powi(2)))
        / N as f64)
        .sqrt();
    let blocks = (N / est.block) as f64;
    let window = est.correlation_window as f64;
    let id = format!("statistics/block_average/{name}");
    vec![
        Row::within(
            format!("{id}/stderr"),
            "SE of the mean at the plateau block",
            est.stderr,
            se_b,
            3.0 * se_b / (2.0 * (blocks - 1.0)).sqrt(),
        ),
        Row::at_least(
            format!("{id}/converged"),
            "plateau found (1 = yes)",
            f64::from(u8::from(est.converged)),
            1.0,
        ),
        Row::at_most(
            format!("{id}/block"),
            "plateau block length / tau_int",
            b / tau,
            64.0,
        ),
        // a plateau found too early passes the stderr row (it compares with SE_b at the
        // chosen b): the exact SE_b/SE_∞ at that b says how much of the error it misses
        {
            let bias = se_b / ((1.0 + a) / ((1.0 - a) * N as f64)).sqrt();
            let quantity = "SE_b / asymptotic SE at the plateau block (exact)";
            if a == 0.0 {
                // for white noise SE_b is the asymptotic SE at every b: 1 by construction
                Row::report(format!("{id}/bias"), quantity, bias, 1.0)
            } else {
                Row::at_least(format!("{id}/bias"), quantity, bias, 0.95)
            }
        },
        Row::within(
            format!("{id}/correlation_time"),
            "integral correlation time (samples)",
            est.correlation_time,
            tau,
            3.0 * tau * (2.0 * (2.0 * window + 1.0) / N as f64).sqrt(),
        ),
    ]
}

fn correlation_rows() -> Vec<Row> {
    let n = 16;
    let mut positions = Vec::new();
    let mut values = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                positions.push([x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5]);
                values.push((2.0 * std::f64::consts::PI * z as f64 / n as f64).cos());
            }
        }
    }
    let (field, occupied) = cell_means(&positions, &values, [n; 3]);
    let vertical = normalised(&correlation_sums(&field, &occupied, n, 2));
    let horizontal = normalised(&correlation_sums(&field, &occupied, n, 0));
    let worst = (0..=n / 2)
        .map(|r| (vertical[r] - (2.0 * std::f64::consts::PI * r as f64 / n as f64).cos()).abs())
        .fold(0.0f64, f64::max);
    let id = "statistics/correlation/cosine";
    vec![
        Row::at_most(
            format!("{id}/vertical"),
            "max |C_z(r) - cos(2 pi r/L)|",
            worst,
            1e-12,
        ),
        Row::within(
            format!("{id}/xi"),
            "first zero of C_z (spacings)",
            first_zero(&vertical).unwrap_or(f64::NAN),
            4.0,
            1e-12,
        ),
        Row::at_most(
            format!("{id}/horizontal"),
            "max |C_x(r) - 1|",
            horizontal
                .iter()
                .map(|c| (c - 1.0).abs())
                .fold(0.0, f64::max),
            1e-12,
        ),
    ]
}

/// The statistics cases.
pub fn cases() -> Vec<Case> {
    let ids = |name: &str| {
        vec![
            format!("statistics/block_average/{name}/stderr"),
            format!("statistics/block_average/{name}/converged"),
            format!("statistics/block_average/{name}/block"),
            format!("statistics/block_average/{name}/bias"),
            format!("statistics/block_average/{name}/correlation_time"),
        ]
    };
    vec![
        Case::new(
            "statistics/block_average/white",
            ids("white"),
            Suite::Quick,
            |_| series_rows("white", 0.0, 31),
        ),
        Case::new(
            "statistics/block_average/ar1",
            ids("ar1"),
            Suite::Quick,
            |_| series_rows("ar1", 0.8, 32),
        ),
        Case::new(
            "statistics/correlation/cosine",
            ["vertical", "xi", "horizontal"]
                .map(|r| format!("statistics/correlation/cosine/{r}"))
                .to_vec(),
            Suite::Quick,
            |_| correlation_rows(),
        ),
    ]
}
