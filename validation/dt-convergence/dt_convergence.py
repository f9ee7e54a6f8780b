"""Runs the dt ladders of run.sh and prints the comparison table (Markdown).

Arguments: the sootpath binary, the baseline case, a work folder, seeds per
dt, and optionally the first point to run (0: all, with the table's header;
K: points K on, with the seeds a full run gives them).
Standard errors: of the mean over a dt's seeds, floored at the Poisson (counts)
or binomial (f_a/f_c) error of the pooled count, so that a few seeds that
happen to agree closely do not make the test stricter than the counting noise.
"""
import json
import math
import subprocess
import sys
import time

binary, case, work, seeds = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
first = int(sys.argv[5]) if len(sys.argv) > 5 else 0

correlated = ['motion.model="correlated"']
# Half the particles 9 um (tau_p about 5.8e-4 s): the box acceleration drifts the
# sizes apart at (tau_9 - tau_5) a_b.
bidisperse = ["particles.count=25000", "particles.second.count=25000", "particles.second.diameter_m=9e-6"]
hot = ["gas.temperature_k=773.15", "gas.velocity_m_s=4.0", "particles.diameter_m=3e-6"]
# name, overrides, end time (s), the dt ladder (s), largest to smallest
POINTS = [
    # From 0.36 tau_eta down: where the held field stops being good enough.
    ("baseline correlated, 5 um", correlated, 0.096, [8e-3, 4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4]),
    ("baseline correlated, tracers", correlated + ["motion.tracer=true"], 0.096,
     [8e-3, 4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4]),
    ("baseline correlated, 5 + 9 um", correlated + bidisperse, 0.096, [4e-3, 2e-3, 1e-3, 5e-4]),
    # From 2.5e-4 s: at 5e-4 s the fastest particle's reach makes the cell list
    # one or two cells an edge, and each re-test after a contact scans the box.
    ("baseline langevin, 5 um", [], 1e-3, [2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5, 5e-6]),
    ("500 C 4 m/s correlated, 3 um", correlated + hot, 0.3, [3e-3, 1.5e-3, 7.5e-4, 3.75e-4]),
    # u' = 0.22 m/s here: at 2.5e-4 s the fastest of 5e4 particles (about 5 u')
    # moves a quarter of the box, and the run refuses the step.
    ("500 C 4 m/s langevin, 3 um", hot, 1e-3, [2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5, 5e-6]),
]


def run(overrides, end, dt, seed, tag):
    out = f"{work}/{tag}"
    cmd = [binary, "run", case, "--out", out, "--seed", str(seed), "--quiet",
           "--set", f"run.dt_s={dt!r}", "--set", f"run.end_time_s={end!r}",
           "--set", f"output.interval_s={end!r}", "--set", "output.write_events=false"]
    for o in overrides:
        cmd += ["--set", o]
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        # A step the run refuses (its reach past half the box) is a row of
        # the table, not the end of the script.
        return done.stderr.strip().splitlines()[-1]
    with open(f"{out}/summary.json") as f:
        s = json.load(f)
    subprocess.run(["rm", "-rf", out], check=True)
    return s


def mean_se(xs, floor):
    m = sum(xs) / len(xs)
    var = sum((x - m) ** 2 for x in xs) / (len(xs) - 1) if len(xs) > 1 else 0.0
    return m, max(math.sqrt(var / len(xs)), floor)


def stats(runs):
    """Mean per run and standard error of collisions, agglomerations, f_a/f_c."""
    n = len(runs)
    c = [r["counts"]["collisions"] for r in runs]
    a = [r["counts"]["agglomerations"] for r in runs]
    out = {
        "collisions": mean_se(c, math.sqrt(sum(c)) / n),
        "agglomerations": mean_se(a, math.sqrt(sum(a)) / n),
    }
    ratios = [x / y for x, y in zip(a, c) if y > 0]
    if ratios and sum(c) > 0:
        p = sum(a) / sum(c)
        out["f_a/f_c"] = mean_se(ratios, math.sqrt(max(p * (1 - p), 0.25 / sum(c)) / sum(c)))
    return out


start = time.time()
if first == 0:
    print("# dt convergence: collisions, agglomerations and f_a/f_c at dt and dt/2\n")
    print(f"{seeds} seeds per dt (each dt its own seeds); mean per run +- standard error; "
          "PASS when |difference| <= 2 standard errors of the difference.\n")
verdicts = []
seed_base = 1 + seeds * sum(len(p[3]) for p in POINTS[:first])
for name, overrides, end, ladder in POINTS[first:]:
    rows = []
    for k, dt in enumerate(ladder):
        print(f"{name}: dt = {dt:g} s, seeds {seed_base}-{seed_base + seeds - 1}", file=sys.stderr)
        runs = [run(overrides, end, dt, seed_base + s, f"r{s}") for s in range(seeds)]
        seed_base += seeds
        refused = [r for r in runs if isinstance(r, str)]
        if refused:
            rows.append((dt, None, refused[0]))
        else:
            rows.append((dt, stats(runs), runs[0]))
    s0 = next(r[2] for r in rows if r[1] is not None)
    t = s0["turbulence"]
    tau_p = s0["stokes"]["relaxation_time_s"]
    print(f"## {name}\n")
    print(f"end time {end} s; tau_p = {tau_p:.3e} s, tau_eta = {t['kolmogorov_time_s']:.3e} s, "
          f"T_L = {t['lagrangian_time_s']:.3e} s; overrides: `{' '.join(overrides) or '(none)'}`\n")
    print("| dt (s) | dt/tau_p | dt/tau_eta | collisions | agglomerations | f_a/f_c | vs next dt |")
    print("|---|---|---|---|---|---|---|")
    for k, (dt, st, why) in enumerate(rows):
        if st is None:
            print(f"| {dt:g} | {dt / tau_p:.3g} | {dt / t['kolmogorov_time_s']:.3g} | "
                  f"refused: {why.removeprefix('error: ')} | | | |")
            continue
        cells = []
        for key in ["collisions", "agglomerations", "f_a/f_c"]:
            if key in st:
                m, se = st[key]
                cells.append(f"{m:.4g} +- {se:.2g}")
            else:
                cells.append("(no collision)")
        verdict = ""
        if k + 1 < len(rows) and rows[k + 1][1] is not None:
            nxt = rows[k + 1][1]
            bad = []
            for key in ["collisions", "agglomerations", "f_a/f_c"]:
                if key in st and key in nxt:
                    (m1, s1), (m2, s2) = st[key], nxt[key]
                    z = abs(m1 - m2) / math.hypot(s1, s2) if s1 or s2 else 0.0
                    if z > 2.0:
                        bad.append(f"{key} {z:.1f} se")
            verdict = "FAIL: " + ", ".join(bad) if bad else "PASS"
            verdicts.append(verdict)
        print(f"| {dt:g} | {dt / tau_p:.3g} | {dt / t['kolmogorov_time_s']:.3g} | "
              + " | ".join(cells) + f" | {verdict} |")
    print(flush=True)
passed = sum(v == "PASS" for v in verdicts)
points = f" --from {first}" if first else ""
print(f"{passed} of {len(verdicts)} comparisons PASS; {time.time() - start:.0f} s wall "
      f"(`validation/dt-convergence/run.sh --seeds {seeds}{points}`, sootpath {s0['run']['commit']}).")
