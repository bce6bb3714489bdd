//! Plots of a run (plotters, PNG and SVG, with the embedded DejaVu Sans font so that no system
//! font is needed): the time series of `⟨V_∥⟩/V_t` and `ΔV_∥,⊥/V_t` (the quantities of the
//! paper's Fig. 4), histograms of the particle velocities at the end of the run (cf. Fig. 3) and
//! the time-averaged correlation of δV_∥ (cf. Fig. 10), the velocity field on the mid-plane at
//! the end (cf. Fig. 2),
//! all in the zero-volume-flux frame; and the microstructure (issue #17 item 5): `S(2π/L)` and
//! the sub-box number variance over time, and the final pair distributions. They are made from
//! the files of the run folder (`timeseries.csv`, `velocities.csv`, `microstructure_series.csv`,
//! `pair_distribution.csv`), so `sedlbm plot DIR` redoes them at any time.

use crate::statistics::microstructure::{SLAB_COMMENT, VARIANCE_PREFIX};
use crate::statistics::slice::{mid_plane, PlaneField};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Size of a plot in pixels (the mid-plane field is wider: two square panels).
const SIZE: (u32, u32) = (960, 720);
const FONT: &str = "sans-serif";
/// Colours of the series of a panel, in order.
const PALETTE: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];

/// Draws with `$draw` into `$stem.png` and `$stem.svg` (the arguments after the drawing area
/// are passed on); returns both paths or leaves the function with the error.
macro_rules! both {
    ($stem:expr, $draw:ident, $($arg:expr),*) => {
        both!(size = SIZE; $stem, $draw, $($arg),*)
    };
    (size = $size:expr; $stem:expr, $draw:ident, $($arg:expr),*) => {{
        let stem: PathBuf = $stem;
        let (png, svg) = (stem.with_extension("png"), stem.with_extension("svg"));
        $draw(BitMapBackend::new(&png, $size).into_drawing_area(), $($arg),*)?;
        $draw(SVGBackend::new(&svg, $size).into_drawing_area(), $($arg),*)?;
        vec![png, svg]
    }};
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // the embedded font is valid by construction; a failure would only lose the labels
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Columns of a CSV file with a header line (the run folder's `timeseries.csv`, ...); lines
/// that start with `#` are comments.
pub fn read_columns(path: &Path, wanted: &[&str]) -> Result<Vec<Vec<f64>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#'));
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| format!("{}: empty", path.display()))?
        .1
        .split(',')
        .collect();
    let index: Vec<usize> = wanted
        .iter()
        .map(|w| {
            header
                .iter()
                .position(|h| h == w)
                .ok_or_else(|| format!("{}: no column '{w}'", path.display()))
        })
        .collect::<Result<_, _>>()?;
    let mut cols = vec![Vec::new(); wanted.len()];
    for (n, line) in lines {
        let fields: Vec<&str> = line.split(',').collect();
        for (c, &i) in index.iter().enumerate() {
            let v = fields
                .get(i)
                .and_then(|f| f.parse::<f64>().ok())
                .ok_or_else(|| format!("{}: line {}: bad value", path.display(), n + 1))?;
            cols[c].push(v);
        }
    }
    Ok(cols)
}

fn range(values: &[&[f64]]) -> (f64, f64) {
    let (lo, hi) = values
        .iter()
        .flat_map(|v| v.iter())
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    (lo - pad, hi + pad)
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Axes with labels on `area`.
fn axes<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    x: (f64, f64),
    y: (f64, f64),
    x_desc: &str,
    y_desc: &str,
) -> Result<Chart<'a, DB>, String> {
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .margin_right(36)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 16))
        .light_line_style(WHITE)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// Draws the legend of `chart`.
fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())
}

/// A white page with a title; returns the area below the title.
fn page<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    root.titled(title, (FONT, 22)).map_err(|e| e.to_string())
}

type Series<'a> = (&'a str, &'a [f64], RGBColor);

/// Lines of `series` over `t` (from 0 to its last value).
fn line_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    t: &[f64],
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
) -> Result<(), String> {
    let (y0, y1) = range(&series.iter().map(|s| s.1).collect::<Vec<_>>());
    let t1 = t.last().copied().unwrap_or(1.0).max(1e-12);
    let mut chart = axes(area, (0.0, t1), (y0, y1), x_desc, y_desc)?;
    for &(label, y, color) in series {
        chart
            .draw_series(LineSeries::new(
                t.iter().zip(y).map(|(&a, &b)| (a, b)),
                color.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
            });
    }
    legend(&mut chart)
}

fn time_series<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cols: &[Vec<f64>],
) -> Result<(), String> {
    let area = page(root, "sedlbm: particle velocities, zero-volume-flux frame")?;
    let panels = area.split_evenly((2, 1));
    line_panel(
        &panels[0],
        &cols[0],
        "t / tau_s",
        "<V_par> / V_t",
        &[("<V_par>/V_t", &cols[1], BLUE)],
    )?;
    line_panel(
        &panels[1],
        &cols[0],
        "t / tau_s",
        "dV / V_t",
        &[
            ("dV_par/V_t", &cols[2], RED),
            ("dV_perp/V_t", &cols[3], GREEN),
        ],
    )?;
    area.present().map_err(|e| e.to_string())
}

/// One histogram panel: bars from `edges[k]` to `edges[k + 1]` for each `(label, densities)`,
/// the first filled, the second outlined.
fn histogram_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    edges: &[f64],
    x_desc: &str,
    bars: [(&str, &[f64]); 2],
) -> Result<(), String> {
    // show only the bins that hold something
    let used: Vec<usize> = (0..edges.len() - 1)
        .filter(|&b| bars.iter().any(|(_, d)| d[b] > 0.0))
        .collect();
    let (lo, hi) = match (used.first(), used.last()) {
        (Some(&a), Some(&b)) => (edges[a], edges[b + 1]),
        _ => (edges[0], edges[edges.len() - 1]),
    };
    let top = bars
        .iter()
        .flat_map(|(_, d)| d.iter())
        .fold(0.0f64, |a, &b| a.max(b))
        * 1.1;
    let mut chart = axes(
        area,
        (lo, hi),
        (0.0, top.max(1e-12)),
        x_desc,
        "probability density",
    )?;
    for (k, (label, d)) in bars.into_iter().enumerate() {
        let style = if k == 0 {
            BLUE.mix(0.5).filled()
        } else {
            RED.stroke_width(2)
        };
        chart
            .draw_series(
                d.iter()
                    .enumerate()
                    .filter(|(_, &h)| h > 0.0)
                    .map(|(b, &h)| Rectangle::new([(edges[b], 0.0), (edges[b + 1], h)], style)),
            )
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], style));
    }
    legend(&mut chart)
}

const PAR: &str = "parallel (settling positive)";
const PERP: &str = "perpendicular (x and y pooled)";

/// Histograms accumulated over the window (`histogram.csv`): velocities and fluctuations.
fn window_histograms<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cols: &[Vec<f64>],
) -> Result<(), String> {
    let area = page(
        root,
        "sedlbm: particle velocities over the averaging window",
    )?;
    let panels = area.split_evenly((2, 1));
    let mut edges = cols[0].clone();
    edges.push(*cols[1].last().unwrap_or(&1.0));
    histogram_panel(
        &panels[0],
        &edges,
        "V / V_t",
        [(PAR, &cols[2]), (PERP, &cols[3])],
    )?;
    histogram_panel(
        &panels[1],
        &edges,
        "dV / <V_par>",
        [(PAR, &cols[4]), (PERP, &cols[5])],
    )?;
    area.present().map_err(|e| e.to_string())
}

/// Histograms of the final velocities (`velocities.csv`).
fn final_histograms<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cols: &[Vec<f64>],
) -> Result<(), String> {
    let area = page(root, "sedlbm: particle velocities at the end of the run")?;
    let perp: Vec<f64> = cols[1].iter().chain(&cols[2]).copied().collect();
    let (lo, hi) = range(&[&cols[0], &perp]);
    const BINS: usize = 60;
    let width = (hi - lo) / BINS as f64;
    let counts = |v: &[f64]| {
        let mut c = vec![0.0f64; BINS];
        for &x in v {
            c[(((x - lo) / width) as usize).min(BINS - 1)] += 1.0;
        }
        let total = v.len().max(1) as f64 * width;
        c.iter().map(|k| k / total).collect::<Vec<f64>>()
    };
    let edges: Vec<f64> = (0..=BINS).map(|b| lo + b as f64 * width).collect();
    histogram_panel(
        &area,
        &edges,
        "V / V_t",
        [(PAR, &counts(&cols[0])), (PERP, &counts(&perp))],
    )?;
    area.present().map_err(|e| e.to_string())
}

fn correlation<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cols: &[Vec<f64>],
) -> Result<(), String> {
    let area = page(
        root,
        "sedlbm: correlation of dV_par, averaged over the window",
    )?;
    line_panel(
        &area,
        &cols[0],
        "r / (r_p phi^-1/3)",
        "C(r)",
        &[
            ("horizontal (x, y)", &cols[1], BLUE),
            ("vertical (gravity)", &cols[2], RED),
        ],
    )?;
    area.present().map_err(|e| e.to_string())
}

/// Floor of the plotted `log10 S(2π/L)`: a structure factor of exactly zero (a perfect
/// lattice) is drawn there instead of at minus infinity.
const LOG_S_FLOOR: f64 = -8.0;

/// The microstructure over time (`microstructure_series.csv`; issue #17 item 5): `log10
/// S(2π/L)` along x, y, z (0 for a random suspension; a horizontally ordered, hyperuniform one
/// falls far below), and the sub-box number variance over Poisson's per subdivision `q` (1 for
/// random positions). `cols[0]` is the time, `cols[1..4]` S along x, y, z, then one column per
/// `labels` entry.
fn microstructure_series<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cols: &[Vec<f64>],
    labels: &[String],
) -> Result<(), String> {
    let area = page(
        root,
        "sedlbm: microstructure over time (random positions: 0 and 1)",
    )?;
    let panels = area.split_evenly((2, 1));
    let log_s: Vec<Vec<f64>> = cols[1..4]
        .iter()
        .map(|c| c.iter().map(|&v| v.log10().max(LOG_S_FLOOR)).collect())
        .collect();
    line_panel(
        &panels[0],
        &cols[0],
        "t / tau_s",
        "log10 S(2 pi / L)",
        &[
            ("along x", &log_s[0], BLUE),
            ("along y", &log_s[1], GREEN),
            ("along z (gravity)", &log_s[2], RED),
        ],
    )?;
    let series: Vec<Series> = labels
        .iter()
        .zip(&cols[4..])
        .enumerate()
        .map(|(k, (l, c))| (l.as_str(), c.as_slice(), PALETTE[k % PALETTE.len()]))
        .collect();
    line_panel(
        &panels[1],
        &cols[0],
        "t / tau_s",
        "number variance / Poisson",
        &series,
    )?;
    area.present().map_err(|e| e.to_string())
}

/// The final pair distributions (`pair_distribution.csv`): isotropic, and of the pairs within a
/// slab of one separation thick, horizontal and vertical; `cols` = r, g, g_h, g_v, with r in
/// units of `unit` (one separation where the file names its slab, else the lattice spacing).
fn pair_distribution<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cols: &[Vec<f64>],
    unit: (f64, &str),
) -> Result<(), String> {
    let area = page(root, "sedlbm: pair distribution of the final positions")?;
    let r: Vec<f64> = cols[0].iter().map(|&r| r / unit.0).collect();
    let one = vec![1.0; r.len()];
    line_panel(
        &area,
        &r,
        unit.1,
        "g(r)",
        &[
            ("isotropic", &cols[1], BLACK),
            ("horizontal (x, y)", &cols[2], BLUE),
            ("vertical (gravity)", &cols[3], RED),
            ("random", &one, RGBColor(150, 150, 150)),
        ],
    )?;
    area.present().map_err(|e| e.to_string())
}

/// The separation `n^{-1/3} L` that `pair_distribution.csv` names as its slab thickness.
fn pair_slab(path: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix(SLAB_COMMENT))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .filter(|v: &f64| v.is_finite() && *v > 0.0)
}

/// The sub-box columns of `microstructure_series.csv` (one per subdivision the run used).
fn variance_columns(path: &Path) -> Result<Vec<String>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let header = text.lines().next().unwrap_or("");
    Ok(header
        .split(',')
        .filter(|h| h.starts_with(VARIANCE_PREFIX))
        .map(str::to_string)
        .collect())
}

/// One panel of the mid-plane field: an arrow per occupied cell of `field` (in the x–z plane,
/// pointing along the velocity, so a settling particle's arrow points down), coloured by its
/// magnitude over `scale` on a viridis scale from 0 to `top`, with a colour bar.
fn plane_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    field: &PlaneField,
    scale: f64,
    top: f64,
    caption: &str,
    bar_desc: &str,
) -> Result<(), String> {
    let (left, bar) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(110));
    let n = field.n as f64;
    let mut chart = ChartBuilder::on(&left)
        .caption(caption, (FONT, 18))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..n, 0.0..n)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x / h")
        .y_desc("z / h")
        .label_style((FONT, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    // arrows of at most 1.6 cells for the largest magnitude shown
    let length = |m: f64| 1.6 * (m / top).min(1.0);
    let arrows: Vec<(f64, f64, [f64; 2], f64)> = field
        .cells
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let v = (*c)?;
            let m = (v[0] * v[0] + v[1] * v[1]).sqrt() / scale;
            (m > 0.0).then(|| {
                let (x, z) = ((i % field.n) as f64 + 0.5, (i / field.n) as f64 + 0.5);
                // in-plane direction: x, and −z for V_par (positive when settling)
                let d = [v[0] / scale / m, -v[1] / scale / m];
                (x, z, d, m)
            })
        })
        .collect();
    let colour = |m: f64| ViridisRGB::get_color_normalized(m.min(top), 0.0, top);
    chart
        .draw_series(arrows.iter().flat_map(|&(x, z, d, m)| {
            let l = length(m);
            let (tail, head) = (
                (x - 0.5 * l * d[0], z - 0.5 * l * d[1]),
                (x + 0.5 * l * d[0], z + 0.5 * l * d[1]),
            );
            // two barbs at ±25° of a third of the length
            let barb = |sign: f64| {
                let (c, s) = (25f64.to_radians().cos(), sign * 25f64.to_radians().sin());
                let b = [-(d[0] * c - d[1] * s), -(d[0] * s + d[1] * c)];
                (head.0 + 0.35 * l * b[0], head.1 + 0.35 * l * b[1])
            };
            let style = colour(m).stroke_width(1);
            [
                PathElement::new(vec![tail, head], style),
                PathElement::new(vec![barb(1.0), head, barb(-1.0)], style),
            ]
        }))
        .map_err(|e| e.to_string())?;
    let mut legend = ChartBuilder::on(&bar)
        .margin(8)
        .margin_top(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..1.0, 0.0..top)
        .map_err(|e| e.to_string())?;
    legend
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(bar_desc)
        .label_style((FONT, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    legend
        .draw_series((0..100).map(|k| {
            let (a, b) = (k as f64 / 100.0 * top, (k + 1) as f64 / 100.0 * top);
            Rectangle::new([(0.0, a), (1.0, b)], colour(0.5 * (a + b)).filled())
        }))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// The largest magnitude of a panel's colour scale: the 98th percentile of the cells'
/// magnitudes over `scale` (so that a few fast cells do not wash out the rest).
fn colour_top(field: &PlaneField, scale: f64) -> f64 {
    let mut m: Vec<f64> = field
        .cells
        .iter()
        .flatten()
        .map(|v| (v[0] * v[0] + v[1] * v[1]).sqrt() / scale)
        .collect();
    if m.is_empty() {
        return 1.0;
    }
    m.sort_by(f64::total_cmp);
    m[((m.len() - 1) as f64 * 0.98) as usize].max(1e-12)
}

/// The paper's Fig. 2 for the end of the run: the particle velocity `V/V_t` and the
/// fluctuation `δV/⟨V_par⟩` on the vertical mid-plane (`cols`: x, y, z, V_par/V_t, V_x/V_t of
/// `velocities.csv`; `n`: nodes per side).
fn mid_plane_field<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cols: &[Vec<f64>],
    n: usize,
) -> Result<(), String> {
    let area = page(
        root,
        "sedlbm: particle velocities on the mid-plane y = L/2 at the end of the run (cf. Fig. 2)",
    )?;
    let positions: Vec<[f64; 3]> = (0..cols[0].len())
        .map(|k| [cols[0][k], cols[1][k], cols[2][k]])
        .collect();
    let count = cols[3].len().max(1) as f64;
    let mean = |c: &[f64]| c.iter().sum::<f64>() / count;
    let (mean_par, mean_x) = (mean(&cols[3]), mean(&cols[4]));
    let v = mid_plane(&positions, &cols[4], &cols[3], n);
    let dx: Vec<f64> = cols[4].iter().map(|v| v - mean_x).collect();
    let dpar: Vec<f64> = cols[3].iter().map(|v| v - mean_par).collect();
    let dv = mid_plane(&positions, &dx, &dpar, n);
    let panels = area.split_evenly((1, 2));
    plane_panel(
        &panels[0],
        &v,
        1.0,
        colour_top(&v, 1.0),
        "V / V_t",
        "|V| / V_t",
    )?;
    let scale = mean_par.abs().max(1e-12);
    plane_panel(
        &panels[1],
        &dv,
        scale,
        colour_top(&dv, scale),
        "dV / <V_par>",
        "|dV| / <V_par>",
    )?;
    area.present().map_err(|e| e.to_string())
}

/// The box's nodes per side from the run's `summary.json`.
fn nodes_per_side(dir: &Path) -> Option<usize> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["lattice"]["nodes_per_side"].as_u64().map(|n| n as usize)
}

/// Makes `timeseries.{png,svg}` and, where `velocities.csv` and `correlation.csv` exist,
/// `histogram.{png,svg}`, `mid_plane.{png,svg}` (with the run's `summary.json`) and
/// `correlation.{png,svg}` in `dir`; where the microstructure files exist,
/// `microstructure_series.{png,svg}` and `pair_distribution.{png,svg}`; returns the
/// files written.
pub fn plot_run(dir: &Path) -> Result<Vec<PathBuf>, String> {
    register_font();
    let mut written = Vec::new();
    let ts = read_columns(
        &dir.join("timeseries.csv"),
        &[
            "t_over_tau_s",
            "v_par_over_vt",
            "dv_par_over_vt",
            "dv_perp_over_vt",
        ],
    )?;
    written.extend(both!(dir.join("timeseries"), time_series, &ts));
    let hist = dir.join("histogram.csv");
    let vel = dir.join("velocities.csv");
    if hist.exists() {
        let mut wanted = vec!["bin_start", "bin_end"];
        wanted.extend(crate::statistics::window::HISTOGRAMS);
        let h = read_columns(&hist, &wanted)?;
        written.extend(both!(dir.join("histogram"), window_histograms, &h));
    } else if vel.exists() {
        let v = read_columns(&vel, &["v_par_over_vt", "v_x_over_vt", "v_y_over_vt"])?;
        written.extend(both!(dir.join("histogram"), final_histograms, &v));
    }
    if let (true, Some(n)) = (vel.exists(), nodes_per_side(dir)) {
        // folders of earlier versions have no positions in velocities.csv: no plot then
        if let Ok(v) = read_columns(&vel, &["x", "y", "z", "v_par_over_vt", "v_x_over_vt"]) {
            let size = (1500, 720);
            written.extend(both!(size = size; dir.join("mid_plane"), mid_plane_field, &v, n));
        }
    }
    let corr = dir.join("correlation.csv");
    if corr.exists() {
        let c = read_columns(&corr, &["r_over_separation", "c_horizontal", "c_vertical"])?;
        written.extend(both!(dir.join("correlation"), correlation, &c));
    }
    let series = dir.join("microstructure_series.csv");
    if series.exists() {
        let names = variance_columns(&series)?;
        let mut wanted = vec!["t_over_tau_s", "s_k1_x", "s_k1_y", "s_k1_z"];
        wanted.extend(names.iter().map(String::as_str));
        let m = read_columns(&series, &wanted)?;
        // a run stopped before its first sample has the header only
        if !m[0].is_empty() {
            let labels: Vec<String> = names
                .iter()
                .map(|n| format!("q = {} sub-boxes per side", &n[VARIANCE_PREFIX.len()..]))
                .collect();
            written.extend(both!(
                dir.join("microstructure_series"),
                microstructure_series,
                &m,
                &labels
            ));
        }
    }
    let pairs = dir.join("pair_distribution.csv");
    if pairs.exists() {
        let g = read_columns(&pairs, &["r", "g", "g_horizontal", "g_vertical"])?;
        let unit = pair_slab(&pairs).map_or((1.0, "r / h"), |s| (s, "r / separation"));
        written.extend(both!(
            dir.join("pair_distribution"),
            pair_distribution,
            &g,
            unit
        ));
    }
    Ok(written)
}

/// A named series of `(x, y, standard error)`.
pub type Series3 = (String, Vec<(f64, f64, f64)>);

/// Points with error bars per group and reference lines, as `STEM.png` and `STEM.svg`.
pub fn points_plot(
    stem: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    groups: &[Series3],
    lines: &[Series3],
) -> Result<Vec<PathBuf>, String> {
    register_font();
    Ok(both!(
        stem.to_path_buf(),
        draw_points,
        title,
        x_desc,
        y_desc,
        groups,
        lines
    ))
}

fn draw_points<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    groups: &[Series3],
    lines: &[Series3],
) -> Result<(), String> {
    let area = page(root, title)?;
    let all = || groups.iter().chain(lines).flat_map(|s| s.1.iter());
    let xs: Vec<f64> = all().map(|p| p.0).collect();
    let ys: Vec<f64> = all()
        .flat_map(|p| {
            let e = if p.2.is_finite() { p.2 } else { 0.0 };
            [p.1 - e, p.1 + e]
        })
        .collect();
    let (x0, x1) = range(&[&xs]);
    let (y0, y1) = range(&[&ys]);
    let mut chart = axes(&area, (x0, x1), (y0, y1), x_desc, y_desc)?;
    for (k, (name, pts)) in groups.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let finite: Vec<&(f64, f64, f64)> = pts.iter().filter(|p| p.1.is_finite()).collect();
        chart
            .draw_series(finite.iter().map(|&&(x, y, e)| {
                let e = if e.is_finite() { e } else { 0.0 };
                ErrorBar::new_vertical(x, y - e, y, y + e, color.filled(), 8)
            }))
            .map_err(|e| e.to_string())?
            .label(name.as_str())
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
    }
    for (k, (name, pts)) in lines.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let mut pts = pts.clone();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let style = color.mix(0.6).stroke_width(1);
        chart
            .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), style))
            .map_err(|e| e.to_string())?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    legend(&mut chart)?;
    area.present().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::statistics::microstructure::microstructure_csv;

    /// `pair_distribution.csv` as a run writes it reads back through its comment line: the
    /// slab thickness is the separation `L n^{-1/3}` (8 particles in a box of 6: 3), and the
    /// columns are the rows that follow, as many as the file has bins.
    #[test]
    fn the_pair_distribution_file_reads_back() {
        let positions: Vec<[f64; 3]> = (0..8)
            .map(|p| [p & 1, (p >> 1) & 1, p >> 2].map(|b| 0.5 + 3.0 * b as f64))
            .collect();
        let (_, pairs) = microstructure_csv(&positions, 6.0);
        let dir = std::env::temp_dir().join(format!("sedlbm-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("pair_distribution.csv");
        std::fs::write(&path, &pairs).unwrap();
        let slab = pair_slab(&path).expect("the slab comment");
        assert!((slab - 3.0).abs() < 1e-12, "{slab}");
        let cols = read_columns(&path, &["r", "g"]).unwrap();
        let rows = pairs.lines().count() - 2;
        assert_eq!((cols[0].len(), cols[1].len()), (rows, rows));
        // a bad value names its line in the file (comment lines counted)
        std::fs::write(&path, "r,g\n# a comment\n0.5,1\n0.7,x\n").unwrap();
        let err = read_columns(&path, &["r", "g"]).unwrap_err();
        assert!(err.ends_with("line 4: bad value"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
