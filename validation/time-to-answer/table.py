"""Tabulates validation/time-to-answer/run.sh's runs (README.md here).
Usage: table.py WORK SECONDS REPEATS SEEDS."""
import csv
import json
import math
import statistics
import sys
from pathlib import Path

work, seconds, repeats, seeds = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3], int(sys.argv[4])


def summary(d):
    return json.loads((Path(d) / "summary.json").read_text())


def pct(lo, hi, v):
    return 100 * (hi - lo) / (2 * v)


print("# Time to a correlated f_c at the baseline (validation/time-to-answer/run.sh)\n")
print("`cases/paper/baseline.toml` under `motion.model = \"correlated\"` (5 um, N = 5e4, 1 mm box, "
      "tau_eta = 21.9 ms); wall times on this machine, 2 threads.\n")

print("## A. One run to 10,000 collisions\n")
print("| dt (s) | dt / tau_eta | runs | wall s (each, alternating) | median wall s | CPU / wall | collisions | end s | f_c (m^-3 s^-1) [95 %] |")
print("|---|---|---|---|---|---|---|---|---|")
rows = [line.split() for line in (work / "a.txt").read_text().splitlines()]
for dt in ["2e-3", "1e-3"]:
    mine = [r for r in rows if r[0] == dt]
    walls = [float(r[2]) for r in mine]
    cpu = [float(r[3]) / float(r[2]) for r in mine]
    s = summary(mine[0][4])
    lo, hi = s["frequencies"]["f_c_per_m3_s_ci95"]
    tau_eta = s["turbulence"]["kolmogorov_time_s"]
    print(f"| {dt} | {float(dt) / tau_eta:.3f} | {len(mine)} | {', '.join(f'{w:.2f}' for w in walls)} | "
          f"{statistics.median(walls):.2f} | {statistics.median(cpu):.2f} | {s['counts']['collisions']} | "
          f"{s['run']['end_time_s']:.3f} | {s['frequencies']['f_c_per_m3_s']:.4e} [{lo:.4e}, {hi:.4e}] "
          f"(+-{pct(lo, hi, s['frequencies']['f_c_per_m3_s']):.2f} %) |")

print("\n## B. Seeds of 0.1 s until the pooled f_c is known to +-1.96 %\n")
st = next(csv.DictReader(open(work / "b" / "stats.csv")))
wall_b, user_b = (float(x) for x in (work / "time-b").read_text().split())
runs = int(st["runs_ok"])
total = round(float(st["collisions_pooled"]) * runs)
v, lo, hi = (float(st[f"f_c_per_m3_s_{k}"]) for k in ["pooled", "pooled_ci95_low", "pooled_ci95_high"])
print("| runs (seeds) | collisions in all | dispersion phi | pooled f_c (m^-3 s^-1) [95 %] | wall s | CPU / wall |")
print("|---|---|---|---|---|---|")
print(f"| {runs} | {total} | {float(st['f_c_per_m3_s_dispersion']):.2f} | {v:.4e} [{lo:.4e}, {hi:.4e}] "
      f"(+-{pct(lo, hi, v):.2f} %) | {wall_b:.1f} | {user_b / wall_b:.2f} |")

print(f"\n## C. Field realisations: {seeds} seeds of 0.9 s (41 tau_eta)\n")
print("| dt (s) | collisions per seed | mean | sd (Poisson sd) | standard error | dispersion phi |")
print("|---|---|---|---|---|---|")
means = {}
for dt in ["2e-3", "1e-3"]:
    c = [summary(work / f"c-{dt}-{s}")["counts"]["collisions"] for s in range(1, seeds + 1)]
    m, sd = statistics.mean(c), statistics.stdev(c)
    phi = sum((x - m) ** 2 / m for x in c) / (len(c) - 1)
    means[dt] = (m, sd / math.sqrt(len(c)))
    print(f"| {dt} | {', '.join(map(str, c))} | {m:.0f} | {sd:.0f} ({math.sqrt(m):.0f}) | {sd / math.sqrt(len(c)):.0f} | {phi:.1f} |")
(a, sa), (b, sb) = means["2e-3"], means["1e-3"]
print(f"\ndt = 2e-3 s against 1e-3 s over 0.9 s: {a - b:+.0f} collisions, "
      f"{(a - b) / math.hypot(sa, sb):+.2f} standard errors of the difference.")
print(f"\n{seconds} s in all; command: validation/time-to-answer/run.sh --repeats {repeats} --seeds {seeds}")
