#!/usr/bin/env python3
"""The paper's statements (docs/model.md section 8, last bullet) beside ours.

Reads OUT/<source>-<detection>/stats.csv (and figures/fig9_fit.csv) of the
sweeps that run.sh runs and prints a Markdown report: one table per
configuration and a verdict matrix. Standard library only.

A trend "rises"/"falls" agrees when the change between the two ends of the
sweep exceeds twice its standard error (replicate std / sqrt(n) at each end);
"stays flat" agrees when the change is within 2 standard errors or within 15 %
of the mean. Ranges compare our mean d_max (+- std) with the paper's.
"""
import csv
import math
import os
import sys

OUT = sys.argv[1]
WALL = sys.argv[2] if len(sys.argv) > 2 else "?"
CONFIGS = [
    (f"{src}-{det}", src, det)
    for src in ("analytic", "given")
    for det in ("trajectory", "stochastic", "paper")
] + [
    # The correlated motion model (trajectory detection), with the analytic
    # turbulence only: Table 1's eta of about 60 um is far below the 1 mm box,
    # where the three-shell field does not represent the turbulence.
    ("analytic-correlated", "analytic", "correlated"),
]
BASE = {
    "particles.diameter_m": 5e-6,
    "particles.count": 50000,
    "gas.velocity_m_s": 2.0,
    "gas.temperature_k": 293.15,
}


def load(name):
    path = os.path.join(OUT, name, "stats.csv")
    if not os.path.exists(path):
        return None
    rows = list(csv.DictReader(open(path)))
    for r in rows:
        for k, v in list(r.items()):
            # An empty cell is an undefined number (f_a/f_c without collisions).
            try:
                r[k] = float(v) if v != "" else float("nan")
            except (TypeError, ValueError):
                pass
    return rows


def series(rows, key):
    """Points along `key` with the other varied keys at the base: sorted by key."""
    pts = []
    for r in rows:
        if r["runs_ok"] < 1:
            continue
        if all(r[k] == v for k, v in BASE.items() if k != key):
            pts.append(r)
    return sorted(pts, key=lambda r: r[key])


def m(r, metric):
    n = max(r["runs_ok"], 1)
    mean, std = r[f"{metric}_mean"], r[f"{metric}_std"]
    se = std / math.sqrt(n) if isinstance(std, float) and math.isfinite(std) else 0.0
    return mean, std, se


def fmt(x):
    if not isinstance(x, float) or not math.isfinite(x):
        return "n/a"
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-2:
        return f"{x:.3g}"
    return f"{x:.3g}"


def trend(rows, key, metric, claim):
    pts = series(rows, key)
    if len(pts) < 2:
        return "n/a", "no data"
    lo, hi = pts[0], pts[-1]
    (m0, s0, e0), (m1, s1, e1) = m(lo, metric), m(hi, metric)
    d = m1 - m0
    se = math.hypot(e0, e1)
    mean = 0.5 * (abs(m0) + abs(m1))
    means = [m(p, metric)[0] for p in pts]
    steps = len(means) - 1
    ups = sum(b > a for a, b in zip(means, means[1:]))
    if claim == "rises":
        ends = d > 2 * se and d > 0
        along = ups >= 2 * steps / 3
    elif claim == "falls":
        ends = d < -2 * se and d < 0
        along = steps - ups >= 2 * steps / 3
    else:
        ends = abs(d) <= 2 * se or (mean > 0 and abs(d) <= 0.15 * mean)
        along = True
    ratio = f"× {m1 / m0:.3g}" if m0 > 0 else "from 0"
    ours = (
        f"{fmt(m0)} ± {fmt(s0)} → {fmt(m1)} ± {fmt(s1)} ({ratio}; "
        f"{ups} of {steps} steps up)"
    )
    verdict = "agree" if ends and along else ("partly" if ends else "DIFFER")
    return verdict, ours


def size_range(rows, key, paper_lo, paper_hi):
    pts = series(rows, key)
    if len(pts) < 2:
        return "n/a", "no data"
    lo, hi = pts[0], pts[-1]
    a, sa, _ = m(lo, "d_max_um")
    b, sb, _ = m(hi, "d_max_um")
    dmin = min(m(p, "d_min_um")[0] for p in pts)
    widens = b > a
    # Agreement: widens, and both ends within 15 % of the paper's d_max.
    close = abs(a - paper_lo) <= 0.15 * paper_lo and abs(b - paper_hi) <= 0.15 * paper_hi
    verdict = "agree" if widens and close else ("trend only" if widens else "DIFFER")
    return verdict, (
        f"[{fmt(dmin)}, {fmt(a)} ± {fmt(sa)}] → [{fmt(dmin)}, {fmt(b)} ± {fmt(sb)}] μm"
    )


def stokes(rows, name):
    pts = [
        (r["stk_eq12_mean"], r["f_a_over_f_c_mean"])
        for r in rows
        if r["runs_ok"] >= 1 and r["f_a_over_f_c_mean"] > 0
    ]

    def fit(ps):
        ps = [(math.log(x), math.log(y)) for x, y in ps if x > 0 and y > 0]
        if len(ps) < 3:
            return float("nan")
        mx = sum(p[0] for p in ps) / len(ps)
        my = sum(p[1] for p in ps) / len(ps)
        sxx = sum((p[0] - mx) ** 2 for p in ps)
        sxy = sum((p[0] - mx) * (p[1] - my) for p in ps)
        return sxy / sxx if sxx > 0 else float("nan")

    b_all = fit(pts)
    b_lo = fit([p for p in pts if p[0] < 0.005])
    b_hi = fit([p for p in pts if p[0] >= 0.005])
    n_lo = sum(p[0] < 0.005 for p in pts)
    falls = math.isfinite(b_all) and b_all < 0
    fast_below = math.isfinite(b_lo) and math.isfinite(b_hi) and abs(b_lo) > abs(b_hi)
    verdict = "agree" if falls and fast_below else ("trend only" if falls else "DIFFER")
    fitfile = os.path.join(OUT, name, "figures", "fig9_fit.csv")
    extra = ""
    if os.path.exists(fitfile):
        f = list(csv.DictReader(open(fitfile)))[0]
        extra = f"; fit f_a/f_c = {float(f['a']):.3g} Stk^{float(f['b']):.3g}, r² = {float(f['r2']):.2f}"
    ours = (
        f"log-log slope {fmt(b_all)} overall, {fmt(b_lo)} below 0.005 ({n_lo} points), "
        f"{fmt(b_hi)} above{extra}"
    )
    return verdict, ours


def stk_span(rows):
    xs = [r["stk_eq12_mean"] for r in rows if r["runs_ok"] >= 1]
    lo, hi = min(xs), max(xs)
    ok = 0.5 <= lo / 3.21e-4 <= 2 and 0.5 <= hi / 3.12e-2 <= 2
    return ("agree" if ok else "DIFFER"), f"{lo:.3g} to {hi:.3g}"


def baseline_range(rows):
    b = [r for r in rows if r["point"] == "base"]
    if not b:
        return "n/a", "no data"
    a, s, _ = m(b[0], "d_max_um")
    ok = abs(a - 9.59) <= 0.15 * 9.59
    return ("agree" if ok else "DIFFER"), f"[5, {fmt(a)} ± {fmt(s)}] μm"


STATEMENTS = [
    ("V1", "f_c rises with volume fraction (N_pi 1e4 → 1e5)", lambda r: trend(r, "particles.count", "f_c_per_m3_s", "rises")),
    ("V2", "f_a rises with volume fraction (N_pi)", lambda r: trend(r, "particles.count", "f_a_per_m3_s", "rises")),
    ("V3", "f_fc rises with volume fraction (N_pi)", lambda r: trend(r, "particles.count", "f_fc_per_m3_s", "rises")),
    ("V4", "f_c rises with volume fraction (d_pi 2 → 9 μm)", lambda r: trend(r, "particles.diameter_m", "f_c_per_m3_s", "rises")),
    ("V5", "f_a rises with volume fraction (d_pi)", lambda r: trend(r, "particles.diameter_m", "f_a_per_m3_s", "rises")),
    ("V6", "f_fc rises with volume fraction (d_pi)", lambda r: trend(r, "particles.diameter_m", "f_fc_per_m3_s", "rises")),
    ("U1", "f_c rises with v (0.15 → 3 m/s)", lambda r: trend(r, "gas.velocity_m_s", "f_c_per_m3_s", "rises")),
    ("U2", "f_a rises with v", lambda r: trend(r, "gas.velocity_m_s", "f_a_per_m3_s", "rises")),
    ("U3", "f_fc rises with v", lambda r: trend(r, "gas.velocity_m_s", "f_fc_per_m3_s", "rises")),
    ("R1", "f_a/f_c falls with d_pi", lambda r: trend(r, "particles.diameter_m", "f_a_over_f_c", "falls")),
    ("R2", "f_a/f_c falls with v", lambda r: trend(r, "gas.velocity_m_s", "f_a_over_f_c", "falls")),
    ("R3", "f_a/f_c stays flat with N_pi", lambda r: trend(r, "particles.count", "f_a_over_f_c", "flat")),
    ("R4", "f_a/f_c stays flat with T (20 → 500 °C)", lambda r: trend(r, "gas.temperature_k", "f_a_over_f_c", "flat")),
    ("S1", "size range widens with N_pi: [5, 7.22] → [5, 12.4] μm", lambda r: size_range(r, "particles.count", 7.22, 12.4)),
    ("S2", "size range widens with v: [5, 8.57] → [5, 12.4] μm", lambda r: size_range(r, "gas.velocity_m_s", 8.57, 12.4)),
    ("S3", "baseline size range [5, 9.59] μm", baseline_range),
    ("K1", "f_a/f_c falls with Stk, fast below 0.005", None),
    ("K2", "Stk spans 3.21e-4 to 3.12e-2", stk_span),
]


def main():
    results = {}
    for name, src, det in CONFIGS:
        rows = load(name)
        if rows is None:
            continue
        res = {}
        for sid, _, f in STATEMENTS:
            res[sid] = stokes(rows, name) if sid == "K1" else f(rows)
        runs = sum(int(r["runs_ok"]) for r in rows)
        failed = sum(int(r["runs_failed"]) for r in rows)
        results[name] = (src, det, res, runs, failed)

    print("# The paper's trends beside sootpath's\n")
    print(
        "Generated by `validation/paper-trends/run.sh` (do not edit; the commentary is in "
        "`validation/paper-trends/README.md`). "
        f"Whole reproduction: {WALL} s of wall time on this machine.\n"
    )
    print(
        "Verdicts: a trend agrees when the change between the ends of the sweep exceeds twice its "
        "standard error (replicate std/sqrt(n)); a flat claim agrees when the change is within "
        "2 standard errors or 15 % of the mean; `partly`: the ends agree but fewer than two thirds "
        "of the steps between points go the claimed way; a size range agrees when it widens and both ends "
        "are within 15 % of the paper's d_max (`trend only`: widens, values off). Values are "
        "mean ± replicate std.\n"
    )
    print("## Verdict matrix\n")
    names = list(results)
    print("| | statement | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for sid, text, _ in STATEMENTS:
        cells = [results[n][2][sid][0] for n in names]
        print(f"| {sid} | {text} | " + " | ".join(cells) + " |")
    print(
        "| | runs finished (failed) | "
        + " | ".join(f"{results[n][3]} ({results[n][4]})" for n in names)
        + " |"
    )
    for n in names:
        src, det, res, runs, failed = results[n]
        turb = (
            "analytic (Fluent pipe estimate)"
            if src == "analytic"
            else "given: the paper's Table 1 k and epsilon, log-interpolated in v"
        )
        what = "correlated motion, trajectory detection" if det == "correlated" else f"{det} detection"
        print(f"\n## {n}: {what}, {turb}\n")
        print("| | the paper says | ours | verdict |")
        print("|---|---|---|---|")
        for sid, text, _ in STATEMENTS:
            v, ours = res[sid]
            print(f"| {sid} | {text} | {ours} | {v} |")


main()
