//! The case-file reference: one line of documentation per key, the presets, and the two texts
//! made from them — the commented case file that `sedlbm init` writes and the markdown table
//! of the README. Defaults are read from [`CaseFile::default`] itself and a test checks that
//! every key the parser accepts is documented here, so the reference cannot drift from the
//! configuration type.

use super::file::CaseFile;
use std::fmt::Write;

/// Documentation of one key.
#[derive(Clone, Copy, Debug)]
pub struct KeyDoc {
    /// Dotted path, e.g. `physics.re_p`.
    pub key: &'static str,
    /// Allowed values or range.
    pub values: &'static str,
    /// What it means, with its source.
    pub doc: &'static str,
}

/// Every key of a case file, in the order of the file.
pub const KEYS: &[KeyDoc] = &[
    KeyDoc { key: "physics.re_p", values: "(0, 1000]", doc: "particle Reynolds number Re_p = V_t d_p/nu (Sec. I); sets the viscosity" },
    KeyDoc { key: "physics.phi", values: "(0, 0.3]", doc: "particle volume fraction phi_p; sets the particle count N_p = phi L^3/V_p" },
    KeyDoc { key: "physics.density_ratio", values: "> 1", doc: "rho_p/rho_l (2.5 in the paper)" },
    KeyDoc { key: "physics.l_over_dp", values: "> 0, L >= 4 nodes", doc: "box size over particle diameter L/d_p (40 to 280 in the paper)" },
    KeyDoc { key: "physics.dp_over_h", values: "(0, 1)", doc: "particle diameter over grid spacing d_p/h (0.1 and 0.25 in the paper)" },
    KeyDoc { key: "physics.particles", values: "integer >= 0, optional", doc: "a particle count instead of the one phi gives (e.g. 1 for a single particle)" },
    KeyDoc { key: "physics.placement", values: "\"random\" | \"fcc\"", doc: "initial positions: statistically uniform (Sec. III) or face-centred cubic" },
    KeyDoc { key: "physics.seed", values: "integer", doc: "seed of the random placement (PCG64)" },
    KeyDoc { key: "physics.two_way", values: "true | false", doc: "particles act on the fluid (two-way coupling, Sec. II.B)" },
    KeyDoc { key: "physics.volume_fraction_terms", values: "true | false", doc: "phi_l in the back-coupling and the mass source f^phi of Eq. (7)" },
    KeyDoc { key: "physics.self_correction", values: "true | false", doc: "self-interaction correction of the sampled fluid velocity (not in the paper)" },
    KeyDoc { key: "physics.compensation", values: "\"total_momentum\" | \"weight\" | \"paper\"", doc: "compensating body force: exact total momentum (default), the net weight only, or Eq. (B2)'s constant" },
    KeyDoc { key: "physics.closures.drag_law", values: "\"paper_piecewise\" | \"schiller_naumann\"", doc: "C_D(Re) of Table I (24/Re below 0.5) or Schiller-Naumann throughout" },
    KeyDoc { key: "physics.closures.drag_density", values: "\"fluid\" | \"particle_as_printed\" | \"particle_same_vt\"", doc: "density in the drag prefactor: rho_l (physical) or Table I's misprinted rho_p, with the physical gravity (particles settle rho_p/rho_l times slower) or with the gravity re-derived so that V_t stays" },
    KeyDoc { key: "physics.closures.hindrance", values: "\"table_i\" | \"text_as_printed\" | \"none\"", doc: "g(phi) = (1-phi)^-2.65 (Table I), the text's (1-phi)^2.65, or 1" },
    KeyDoc { key: "physics.closures.lift", values: "\"saffman_mei\" | \"saffman_mei_as_printed\" | \"mclaughlin_mei\" | \"saffman_mei_lateral\" | \"off\"", doc: "Saffman-Mei lift with e^(-0.1 Re) (Mei 1992), Table I's e^(+0.1 Re), Saffman-Mei times McLaughlin's (1991) weak-shear factor J(eps)/J(inf) (issue #17), Saffman-Mei without its component along gravity (issue #17's diagnostic, not a physical closure), or none" },
    KeyDoc { key: "physics.closures.added_mass", values: ">= 0", doc: "effective added-mass coefficient C_m (Table I as printed: 0.25; a sphere: 0.5)" },
    KeyDoc { key: "physics.closures.stress_gradient_gravity", values: "\"dropped\" | \"domain_average\" | \"local\"", doc: "gravity part of F_S: dropped (B4 counts the compensating force twice; n = 4.65), or Eq. (B5) as printed with the domain-average or local phi (n = 3.65)" },
    KeyDoc { key: "physics.closures.gravity_mixture", values: "\"local\" | \"domain_average\"", doc: "phi of the mixture density in F_G (App. B: local)" },
    KeyDoc { key: "physics.closures.hindrance_volume_fraction", values: "\"local\" | \"domain_average\"", doc: "phi of the drag hindrance g(phi): the particle's (Table I) or the domain's" },
    KeyDoc { key: "physics.closures.fluid_acceleration", values: "\"material\" | \"local\" | \"zero\"", doc: "D_t u in F_S and F_A: material derivative, its local part, or zero" },
    KeyDoc { key: "physics.closures.lift_vorticity", values: "\"grid\" | \"oseen_filtered\"", doc: "vorticity the lift samples: the grid's (the paper), or Gaussian-filtered at the Oseen length nu/V_t (issue #17)" },
    KeyDoc { key: "numerics.steps_per_stokes", values: ">= 1", doc: "time steps per Stokes time tau_s = r_p/V_t (1000 in the paper): sets V_t (Mach number sqrt(3) V_t) and nu = V_t d_p/Re_p (tau = 1/2 + 3 nu) in lattice units, and the particle response time in steps; counts outside 10-1000 (timestep/* verifies them) are warned about" },
    KeyDoc { key: "numerics.kernel", values: "\"fast\" | \"reference\"", doc: "fluid kernel: the fast path or the explicit reference (equal to round-off)" },
    KeyDoc { key: "numerics.threads", values: "integer >= 1, optional", doc: "worker threads (default: all cores; --threads overrides); results do not depend on it" },
    KeyDoc { key: "numerics.integrator", values: "\"exponential\" | \"explicit_rk2\"", doc: "particle integrator: exponential (stable for any step) or Heun" },
    KeyDoc { key: "numerics.ghost_relaxation", values: "\"step_invariant\" | \"fixed\"", doc: "ghost rates: the paper's at its 1000 steps per tau_s carried to the count used, so that the scheme's steady states do not depend on the count (issue #15), or the printed factors -0.8 and 0 at every count; the same at 1000" },
    KeyDoc { key: "run.duration_stokes", values: "> 0", doc: "duration in Stokes times (5000 in the paper)" },
    KeyDoc { key: "run.average_from_stokes", values: "[0, duration), optional", doc: "start of the averaging window (default: half the duration; the paper averages the last 2500 of 5000)" },
    KeyDoc { key: "run.sample_every_stokes", values: "> 0", doc: "interval of the time series samples (5 in the paper)" },
    KeyDoc { key: "run.output_every_stokes", values: "> 0, optional", doc: "interval of the VTK outputs (fluid .vti, particles .vtp); none if left out" },
    KeyDoc { key: "run.checkpoint_every_stokes", values: "> 0", doc: "interval of the checkpoints (also written at the end and on SIGINT/SIGTERM)" },
];

/// The named presets of `sedlbm init --preset`.
pub const PRESETS: &[(&str, &str)] = &[
    ("quick", "a small two-way-coupled suspension (20^3 nodes, ~9800 particles) that runs in about a minute on 2 cores, with checkpoints and VTK output"),
    ("paper-fig1", "the paper's Fig. 1 case: Re_p = 0.05, phi_p = 0.01, L/d_p = 200, d_p/h = 0.25, 5000 Stokes times (~1.5 days on 2 cores)"),
];

/// The case file of a preset.
pub fn preset(name: &str) -> Result<CaseFile, String> {
    match name {
        "paper-fig1" => Ok(CaseFile::default()),
        "quick" => {
            let mut f = CaseFile::default();
            f.physics.l_over_dp = 80.0;
            f.numerics.steps_per_stokes = 100.0;
            f.run.duration_stokes = 200.0;
            f.run.sample_every_stokes = 1.0;
            f.run.output_every_stokes = Some(20.0);
            f.run.checkpoint_every_stokes = 20.0;
            Ok(f)
        }
        other => Err(format!(
            "unknown preset '{other}'; available: {}",
            PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
        )),
    }
}

/// The value of a dotted key in a serialised case, if set.
fn lookup<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut value = table.get(parts.next()?)?;
    for part in parts {
        value = value.as_table()?.get(part)?;
    }
    Some(value)
}

/// Every leaf key of a serialised case (dotted).
pub fn leaf_keys(table: &toml::Table) -> Vec<String> {
    let mut keys = Vec::new();
    fn walk(prefix: &str, table: &toml::Table, keys: &mut Vec<String>) {
        for (k, v) in table {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(t) => walk(&path, t, keys),
                _ => keys.push(path),
            }
        }
    }
    walk("", table, &mut keys);
    keys
}

fn serialised(file: &CaseFile) -> toml::Table {
    toml::Table::try_from(file).expect("case files serialise")
}

/// The section of a dotted key (everything before the last dot).
fn section(key: &str) -> &str {
    key.rsplit_once('.').map_or("", |(s, _)| s)
}

/// A commented case file with the values of `file` (keys left unset are shown commented out).
pub fn commented(file: &CaseFile, title: &str) -> String {
    let values = serialised(file);
    let mut out = String::new();
    writeln!(out, "# sedlbm case file: {title}").unwrap();
    writeln!(
        out,
        "# Dimensionless inputs; converted to lattice units by `sedlbm case FILE`. Each key: meaning; allowed values."
    )
    .unwrap();
    let mut current = "";
    for k in KEYS {
        let sec = section(k.key);
        if sec != current {
            writeln!(out, "\n[{sec}]").unwrap();
            current = sec;
        }
        let name = &k.key[sec.len() + 1..];
        writeln!(out, "# {}; {}", k.doc, k.values).unwrap();
        match lookup(&values, k.key) {
            Some(v) => writeln!(out, "{name} = {v}").unwrap(),
            None => writeln!(out, "# {name} =").unwrap(),
        }
    }
    out
}

/// The markdown table of all keys with their defaults (the README's case-file reference).
pub fn markdown() -> String {
    let defaults = serialised(&CaseFile::default());
    let mut out = String::from("| key | default | values | meaning |\n|---|---|---|---|\n");
    for k in KEYS {
        let default = lookup(&defaults, k.key).map_or("(unset)".to_string(), |v| v.to_string());
        writeln!(
            out,
            "| `{}` | `{}` | {} | {} |",
            k.key,
            default,
            k.values.replace('|', "\\|"),
            k.doc
        )
        .unwrap();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_accepted_key_is_documented_and_every_documented_key_accepted() {
        let mut full = CaseFile::default();
        full.physics.particles = Some(10);
        full.numerics.threads = Some(1);
        full.run.average_from_stokes = Some(1.0);
        full.run.output_every_stokes = Some(1.0);
        let mut serialised_keys = leaf_keys(&serialised(&full));
        serialised_keys.sort();
        let mut documented: Vec<String> = KEYS.iter().map(|k| k.key.to_string()).collect();
        documented.sort();
        assert_eq!(serialised_keys, documented);
    }

    #[test]
    fn commented_presets_parse_back_to_themselves() {
        for (name, _) in PRESETS {
            let file = preset(name).unwrap();
            let text = commented(&file, name);
            assert_eq!(CaseFile::parse(&text, name).unwrap(), file, "{text}");
        }
        assert!(preset("fast").unwrap_err().contains("quick, paper-fig1"));
    }

    #[test]
    fn readme_carries_the_current_reference() {
        let readme = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"));
        assert!(
            readme.contains(&markdown()),
            "README.md's case-file reference is stale; paste the output of `sedlbm init --reference`:\n{}",
            markdown()
        );
    }
}
