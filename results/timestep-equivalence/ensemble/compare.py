#!/usr/bin/env python3
"""Issue #15 item 2: ensemble comparison of step counts (run from this folder).

For each Re_p, step count and ghost reading: the mean over the seeds of each run's window
mean (100-300 tau_s, summary.json), its standard error from the seed-to-seed spread
(independent realisations: the error is not a block-analysis lower bound), and the difference
from the 1000-step ensemble in units of the combined standard error. Also the paired
difference (same seed, same initial state) with its own standard error."""
import json, glob, math, os, sys

def window(path):
    return json.load(open(path))["window"]

QUANTITIES = [
    ("v_par_over_v1", "<V_par>/V_1"),
    ("dv_par_over_v_par", "dV_par/<V_par>"),
    ("dv_perp_over_v_par", "dV_perp/<V_par>"),
    ("xi_h", "xi_h/separation"),
]

def values(run, v1):
    w = window(run)
    xi = w["correlation"].get("xi_horizontal_over_separation")
    return {
        "v_par_over_v1": w["v_par_over_vt"]["mean"] / v1,
        "dv_par_over_v_par": w["dv_par_over_v_par"]["mean"],
        "dv_perp_over_v_par": w["dv_perp_over_v_par"]["mean"],
        "xi_h": xi if xi is not None else float("nan"),
    }

def stats(xs):
    xs = [x for x in xs if not math.isnan(x)]
    n = len(xs)
    if n < 2:
        return (xs[0] if xs else float("nan"), float("nan"), n)
    m = sum(xs) / n
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1))
    return (m, sd / math.sqrt(n), n)

out = []
for re in ["0.05", "0.33"]:
    variants = [("1000", ""), ("50", ""), ("20", ""), ("50", "_fixed"), ("20", "_fixed")]
    data = {}
    for steps, g in variants:
        single = f"runs/re{re}_single_steps{steps}{g}/summary.json"
        if not os.path.exists(single):
            continue
        v1 = window(single)["v_par_over_vt"]["mean"]
        runs = {}
        for r in sorted(glob.glob(f"runs/re{re}_s[0-9]*_steps{steps}{g}/summary.json")):
            seed = r.split(f"re{re}_s")[1].split("_")[0]
            runs[seed] = values(r, v1)
        data[(steps, g)] = (v1, runs)
    ref = data.get(("1000", ""))
    if not ref:
        continue
    seeds = sorted(ref[1])
    out.append(f"\n### Re_p = {re} (V_1/V_t: " + ", ".join(
        f"{s}{g or ''} {v[0]:.5f}" for (s, g), v in data.items()) + ")\n")
    out.append("| steps per tau_s, ghosts | seeds | " + " | ".join(
        f"{label} (mean ± se)" for _, label in QUANTITIES) + " |")
    out.append("|---|---|" + "---|" * len(QUANTITIES))
    for (steps, g), (v1, runs) in data.items():
        common = [s for s in seeds if s in runs]
        cells = []
        for q, _ in QUANTITIES:
            m, se, n = stats([runs[s][q] for s in common])
            cell = f"{m:.4f} ± {se:.4f}"
            if (steps, g) != ("1000", ""):
                m0, se0, _ = stats([ref[1][s][q] for s in common])
                z = (m - m0) / math.hypot(se, se0) if se > 0 else float("nan")
                pm, pse, _ = stats([runs[s][q] - ref[1][s][q] for s in common])
                cell += f"; Δ = {m - m0:+.4f} ({z:+.1f} σ; paired {pm:+.4f} ± {pse:.4f})"
            cells.append(cell)
        name = f"{steps}, {'fixed' if g else 'step_invariant'}"
        out.append(f"| {name} | {len(common)} | " + " | ".join(cells) + " |")
print("\n".join(out))
