#!/usr/bin/env python3
"""Tables and SVG figures of the model-choice study (docs/correlated.md section 7)
from the three sweeps run.sh makes: OUT/a-langevin, OUT/b-correlated,
OUT/c-sommerfeld. Counts are pooled over a point's seeds; intervals are exact
Poisson (Garwood) 95 % intervals of the pooled collision count, Wilson 95 %
intervals of f_a/f_c. Standard library only.
Usage: tabulate.py OUT [--wall S] [--threads N] [--load "L1 L5 L15"]"""

import csv
import json
import math
import os
import shutil
import subprocess
import sys

MODELS = [
    ("a-langevin", "(a) langevin + trajectory", "#1f77b4"),
    ("b-correlated", "(b) correlated + trajectory", "#d62728"),
    ("c-sommerfeld", "(c) langevin + stochastic + sommerfeld", "#2ca02c"),
]
THEORY = [
    ("kinetic", "kinetic theory", "#555555", "6,3"),
    ("saffman_turner", "Saffman-Turner", "#9467bd", "2,3"),
    ("kinetic_corr", "kinetic x (1 - R)^1/2", "#8c564b", "10,3,2,3"),
]
KEYS = ["particles.diameter_m", "particles.count", "gas.velocity_m_s", "gas.temperature_k"]


def poisson_cdf(k, lam):
    """P(X <= k) for X ~ Poisson(lam), summed in logs."""
    if lam == 0:
        return 1.0
    term = -lam
    total = math.exp(term)
    for i in range(1, k + 1):
        term += math.log(lam) - math.log(i)
        total += math.exp(term)
    return min(total, 1.0)


def garwood(k):
    """Exact 95 % interval of a Poisson mean from k counts."""
    if k > 2000:  # the normal limit, well within the exact one's accuracy here
        s = 1.96 * math.sqrt(k)
        return k - s, k + s

    def solve(f, lo, hi):
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if f(mid):
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    hi_bound = k + 10 * math.sqrt(k + 1) + 10
    lower = 0.0 if k == 0 else solve(lambda l: poisson_cdf(k - 1, l) > 0.975, 0.0, hi_bound)
    upper = solve(lambda l: poisson_cdf(k, l) > 0.025, 0.0, hi_bound)
    return lower, upper


def wilson(a, n):
    if n == 0:
        return float("nan"), float("nan")
    z = 1.96
    p = a / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return c - h, c + h


def load(out, model):
    """Points of one sweep: key values and the pooled results of its seeds."""
    d = os.path.join(out, model)
    with open(os.path.join(d, "results.csv"), newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "ok"]
    points = {}
    for r in rows:
        s = json.load(open(os.path.join(d, "runs", r["name"], "summary.json")))
        p = points.setdefault(r["point"], {"keys": tuple(float(r[k]) for k in KEYS), "runs": []})
        p["runs"].append((r["name"], s))
    for p in points.values():
        runs = [s for _, s in p["runs"]]
        s0 = runs[0]
        volume = s0["case"]["domain"]["edge_m"] ** 3
        t = s0["case"]["run"]["end_time_s"]
        n = len(runs)
        c = sum(s["counts"]["collisions"] for s in runs)
        a = sum(s["counts"]["agglomerations"] for s in runs)
        lo, hi = garwood(c)
        th = s0["theory"]
        r_corr = math.exp(-0.55 * s0["stokes"]["lagrangian"] ** 0.4)
        kin = th["kinetic_collisions"]
        if "kinetic_correlated_collisions" in th:  # the run's own line agrees with this one
            assert abs(th["kinetic_correlated_collisions"] / (kin * math.sqrt(1 - r_corr)) - 1) < 1e-9
        scale = 1.0 / (volume * t)
        p.update(
            n=n,
            collisions=c,
            agglomerations=a,
            per_run=c / n,
            per_run_ci=(lo / n, hi / n),
            f_c=c / n * scale,
            f_c_ci=(lo / n * scale, hi / n * scale),
            f_a=a / n * scale,
            ratio=a / c if c else float("nan"),
            ratio_ci=wilson(a, c),
            d_max_um=max(s["particles"]["d_max_m"] for s in runs) * 1e6,
            stk=s0["stokes"]["paper_eq12"],
            st_l=s0["stokes"]["lagrangian"],
            R=r_corr,
            theory={
                "kinetic": kin * scale,
                "saffman_turner": th["saffman_turner_collisions"] * scale,
                "kinetic_corr": kin * math.sqrt(1 - r_corr) * scale,
            },
            theory_runs={
                "kinetic": kin,
                "saffman_turner": th["saffman_turner_collisions"],
                "kinetic_corr": kin * math.sqrt(1 - r_corr),
            },
            wall_s=sum(s["run"]["wall_time_s"] for s in runs),
        )
    return points


def base_keys(points):
    """The baseline: each key's most common value over the one-at-a-time points."""
    vals = [p["keys"] for p in points.values()]
    return tuple(max(set(v[i] for v in vals), key=lambda x: sum(1 for w in vals if w[i] == x)) for i in range(4))


def curve(points, base, i):
    """Points varying key i only, sorted by it."""
    sel = [p for p in points.values() if all(p["keys"][j] == base[j] for j in range(4) if j != i)]
    return sorted(sel, key=lambda p: p["keys"][i])


def g(x, digits=3):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}g}"


# ---------------------------------------------------------------- SVG
W, H, L, R_, T, B = 900, 440, 80, 280, 40, 60  # the legend sits in the right margin


def svg_plot(path, title, xlabel, ylabel, series, lines, logx=False, logy=True):
    """series: (label, colour, [(x, y, ylo, yhi, upper_limit_only)]);
    lines: (label, colour, dash, [(x, y)])."""
    pts = [(x, y) for _, _, s in series for (x, y, lo, hi, ul) in s] + [xy for _, _, _, l in lines for xy in l]
    pts += [(x, v) for _, _, s in series for (x, y, lo, hi, ul) in s for v in (lo, hi)]
    xs = [x for x, _ in pts]
    ys = [y for _, y in pts if (y > 0 if logy else math.isfinite(y))]
    fx = (lambda v: math.log10(v)) if logx else (lambda v: v)
    fy = (lambda v: math.log10(v)) if logy else (lambda v: v)
    x0, x1 = fx(min(xs)), fx(max(xs))
    y0, y1 = fy(min(ys)), fy(max(ys))
    if logy:
        y0, y1 = math.floor(y0), math.ceil(y1)
    else:
        y0, y1 = 0.0, max(y1 * 1.1, 1e-300)
    padx = 0.05 * (x1 - x0 or 1)
    x0, x1 = x0 - padx, x1 + padx
    px = lambda v: L + (fx(v) - x0) / (x1 - x0) * (W - L - R_)
    py = lambda v: H - B - (fy(max(v, 10 ** y0 if logy else v)) - y0) / (y1 - y0) * (H - T - B)
    o = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
         f'<rect width="{W}" height="{H}" fill="white"/>',
         f'<text x="{(L + W - R_) / 2}" y="22" text-anchor="middle" font-size="14">{title}</text>',
         f'<rect x="{L}" y="{T}" width="{W-L-R_}" height="{H-T-B}" fill="none" stroke="black"/>',
         f'<text x="{(L+W-R_)/2}" y="{H-15}" text-anchor="middle">{xlabel}</text>',
         f'<text transform="translate(18,{(T+H-B)/2}) rotate(-90)" text-anchor="middle">{ylabel}</text>']
    if logy:
        for e in range(int(y0), int(y1) + 1):
            y = py(10.0 ** e)
            o.append(f'<line x1="{L}" x2="{W-R_}" y1="{y:.1f}" y2="{y:.1f}" stroke="#ddd"/>')
            o.append(f'<text x="{L-6}" y="{y+4:.1f}" text-anchor="end">1e{e}</text>')
    else:
        for k in range(6):
            v = y0 + k * (y1 - y0) / 5
            y = py(v)
            o.append(f'<line x1="{L}" x2="{W-R_}" y1="{y:.1f}" y2="{y:.1f}" stroke="#ddd"/>')
            o.append(f'<text x="{L-6}" y="{y+4:.1f}" text-anchor="end">{v:.2g}</text>')
    if logx:
        ticks = [10.0 ** e for e in range(math.floor(x0), math.ceil(x1) + 1)]
    else:
        ticks = [x0 + padx + k * (x1 - x0 - 2 * padx) / 5 for k in range(6)]
    for v in ticks:
        x = px(v)
        if L <= x <= W - R_:
            o.append(f'<text x="{x:.1f}" y="{H-B+16}" text-anchor="middle">{v:.3g}</text>')
    for label, colour, dash, l in lines:
        d = " ".join(f"{px(x):.1f},{py(y):.1f}" for x, y in l if (y > 0 or not logy))
        o.append(f'<polyline points="{d}" fill="none" stroke="{colour}" stroke-dasharray="{dash}"/>')
    for label, colour, s in series:
        d = " ".join(f"{px(x):.1f},{py(y):.1f}" for x, y, _, _, ul in s if not ul and (y > 0 or not logy))
        o.append(f'<polyline points="{d}" fill="none" stroke="{colour}"/>')
        for x, y, lo, hi, ul in s:
            cx = px(x)
            if ul:  # no event: a downward triangle at the 95 % upper limit
                cy = py(hi)
                o.append(f'<path d="M{cx-5:.1f},{cy-4:.1f} L{cx+5:.1f},{cy-4:.1f} L{cx:.1f},{cy+5:.1f} Z" fill="none" stroke="{colour}"/>')
                continue
            if math.isfinite(lo) and math.isfinite(hi):
                o.append(f'<line x1="{cx:.1f}" x2="{cx:.1f}" y1="{py(lo):.1f}" y2="{py(hi):.1f}" stroke="{colour}"/>')
            o.append(f'<circle cx="{cx:.1f}" cy="{py(y):.1f}" r="3.5" fill="{colour}"/>')
    entries = [(lab, c, None) for lab, c, _ in series] + [(lab, c, d) for lab, c, d, _ in lines]
    lx = W - R_ + 12
    for k, (lab, c, dash) in enumerate(entries):
        y = T + 16 + 16 * k
        if dash:
            o.append(f'<line x1="{lx}" x2="{lx+24}" y1="{y-4}" y2="{y-4}" stroke="{c}" stroke-dasharray="{dash}"/>')
        else:
            o.append(f'<circle cx="{lx+12}" cy="{y-4}" r="3.5" fill="{c}"/>')
        o.append(f'<text x="{lx+30}" y="{y}">{lab}</text>')
    o.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(o) + "\n")


def size_distribution(out, model, runs):
    """The pooled final size distribution of a point's runs: {bin_lower_um: count per run}."""
    pooled = {}
    for name, _ in runs:
        with open(os.path.join(out, model, "runs", name, "size_distribution.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        t_end = max(float(r["time_s"]) for r in rows)
        for r in rows:
            if float(r["time_s"]) == t_end:
                b = float(r["bin_lower_um"]) + 0.5 * (float(r["bin_upper_um"]) - float(r["bin_lower_um"]))
                pooled[b] = pooled.get(b, 0) + int(r["count"])
    return t_end, {b: c / len(runs) for b, c in pooled.items()}


def main():
    args = sys.argv[1:]
    out = args[0]
    opt = dict(zip(args[1::2], args[2::2]))
    data = {m: load(out, m) for m, _, _ in MODELS}
    base = base_keys(data["a-langevin"])
    figs = os.path.join(out, "figures")
    os.makedirs(figs, exist_ok=True)
    lines = []
    w = lines.append
    w("# The model-choice study: measured table")
    w("")
    w("Written by `validation/model-choice/tabulate.py` from the sweeps of `run.sh`")
    w("(cases/paper/paper.toml's points; docs/correlated.md section 7). Per point and")
    w("model: runs (seeds), collisions per run pooled over the seeds with the exact")
    w("Poisson 95 % interval, f_c and f_a (1/(m^3 s)), f_a/f_c with its Wilson 95 %")
    w("interval, the largest final diameter over the seeds (um); then the theory lines")
    w("as collisions per run and f_c: kinetic theory (independent velocities of std u'),")
    w("Saffman-Turner (zero inertia in the Kolmogorov shear), kinetic x (1 - R)^1/2")
    w("with R = exp(-0.55 St_L^0.4) (Sommerfeld's partner correlation).")
    w("")
    if "--wall" in opt:
        w(f"The last run.sh: {opt['--wall']} s on {opt.get('--threads', '?')} threads (runs it resumed from an "
          "earlier call are not counted), load average "
          f"{opt.get('--load', '?')} (1, 5, 15 min) at the end; seeds per point: "
          + ", ".join(f"{m} {max(p['n'] for p in data[m].values())}" for m, _, _ in MODELS) + ".")
        w("Run time per model (sum of the runs' own wall times): "
          + ", ".join(f"{m} {sum(p['wall_s'] for p in data[m].values()):.0f} s" for m, _, _ in MODELS) + ".")
        w("")
    w("| d_pi um | N_pi | v m/s | T K | Stk | R | model | runs | collisions/run [95 %] | f_c | f_a | f_a/f_c [95 %] | d_max um |")
    w("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    order = sorted(data["a-langevin"], key=lambda k: data["a-langevin"][k]["keys"])
    for pt in order:
        for m, label, _ in MODELS:
            p = data[m].get(pt)
            if p is None:
                continue
            k = p["keys"]
            lo, hi = p["per_run_ci"]
            rl, rh = p["ratio_ci"]
            w(f"| {k[0]*1e6:g} | {k[1]:g} | {k[2]:g} | {k[3]:g} | {p['stk']:.3g} | {p['R']:.3f} | {m[0]} | {p['n']} "
              f"| {g(p['per_run'], 4)} [{g(lo, 4)}, {g(hi, 4)}] | {g(p['f_c'])} | {g(p['f_a'])} "
              f"| {g(p['ratio'])} [{g(rl, 2)}, {g(rh, 2)}] | {p['d_max_um']:.3f} |")
    w("")
    w("Theory lines (collisions per run / f_c):")
    w("")
    w("| d_pi um | N_pi | v m/s | T K | kinetic | Saffman-Turner | kinetic x (1 - R)^1/2 |")
    w("|---|---|---|---|---|---|---|")
    for pt in order:
        p = data["a-langevin"][pt]
        k = p["keys"]
        cells = " | ".join(f"{g(p['theory_runs'][t], 4)} / {g(p['theory'][t])}" for t, _, _, _ in THEORY)
        w(f"| {k[0]*1e6:g} | {k[1]:g} | {k[2]:g} | {k[3]:g} | {cells} |")
    w("")
    # f_c against v and d
    for i, name, xlabel, scale in [(2, "fc_vs_v", "gas velocity v (m/s)", 1.0), (0, "fc_vs_d", "initial diameter d_pi (um)", 1e6)]:
        series = []
        for m, label, colour in MODELS:
            c = curve(data[m], base, i)
            series.append((label, colour, [(p["keys"][i] * scale, p["f_c"], p["f_c_ci"][0], p["f_c_ci"][1], p["collisions"] == 0) for p in c]))
        c = curve(data["a-langevin"], base, i)
        th = [(label, colour, dash, [(p["keys"][i] * scale, p["theory"][t]) for p in c]) for t, label, colour, dash in THEORY]
        svg_plot(os.path.join(figs, name + ".svg"), f"f_c against {xlabel.split(' (')[0]}", xlabel, "f_c (1/(m^3 s))", series, th)
        w(f"![{name}](figures/{name}.svg)")
    # f_a/f_c against Stk (every point)
    series = []
    for m, label, colour in MODELS:
        pts = sorted((p for p in data[m].values() if p["collisions"] > 0), key=lambda p: p["stk"])
        series.append((label, colour, [(p["stk"], p["ratio"], p["ratio_ci"][0], p["ratio_ci"][1], False) for p in pts]))
    svg_plot(os.path.join(figs, "ratio_vs_stk.svg"), "f_a/f_c against Stk (all points; cf. the paper's Fig. 9)",
             "Stokes number Stk (paper eq. 12)", "f_a/f_c", series, [], logx=True, logy=False)
    w("![ratio_vs_stk](figures/ratio_vs_stk.svg)")
    # size distributions at the baseline
    series = []
    bpt = [k for k, p in data["a-langevin"].items() if p["keys"] == base][0]
    t_end = None
    for m, label, colour in MODELS:
        if bpt not in data[m]:
            continue
        t_end, dist = size_distribution(out, m, data[m][bpt]["runs"])
        series.append((label, colour, [(b, c, c, c, False) for b, c in sorted(dist.items()) if c > 0]))
    svg_plot(os.path.join(figs, "size_distribution_baseline.svg"), f"Size distribution at {t_end:g} s, baseline (per run)",
             "diameter (um, bin centre)", "particles per 0.1 um bin", series, [])
    w("![size_distribution_baseline](figures/size_distribution_baseline.svg)")
    with open(os.path.join(out, "model_choice.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    png_copies(figs)


def png_copies(figs):
    """A PNG beside every SVG figure, as the other figures of the project
    have: rasterised by rsvg-convert (Debian's librsvg2-bin) at 2x, where it
    is installed; otherwise say so, and the SVGs stand alone."""
    tool = shutil.which("rsvg-convert")
    svgs = sorted(f for f in os.listdir(figs) if f.endswith(".svg"))
    if tool is None:
        print("tabulate.py: rsvg-convert not found (apt-get install librsvg2-bin): "
              "the figures are written as SVG only", file=sys.stderr)
        return
    for name in svgs:
        svg = os.path.join(figs, name)
        subprocess.run([tool, "--zoom", "2", "--background-color", "white",
                        "--output", svg[:-4] + ".png", svg], check=True)


if __name__ == "__main__":
    main()
