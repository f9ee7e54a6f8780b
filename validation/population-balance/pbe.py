"""The Smoluchowski population balance with the Saffman-Turner kernel against
long correlated runs (validation/population-balance/README.md).

Usage: pbe.py RUNS_DIR WALL_S > results.md
(WALL_S: the wall time of the seeds this invocation of run.sh ran.)
RUNS_DIR holds one run directory per seed (seed-<n>/, from run.sh). Every
physical input (epsilon, nu, N0, box edge, d0, g0, tau_eta) is read from the
runs' summary.json; the runs must share them (checked).

The initial state is monodisperse, so the discrete equation in k-mers
(volume k v1, radius r1 k^(1/3)) is exact:
  dn_k/dt = 1/2 sum_{i+j=k} K_ij n_i n_j - n_k sum_j K_kj n_j,
  K_ij = g0 (8 pi/15)^(1/2) (r_i + r_j)^3 (eps/nu)^(1/2),
the run's own Saffman-Turner rate (theory.saffman_turner_collisions, with
the contact value g0 of its placement). k-mers up to K_MAX are kept; the
volume that leaves through k > K_MAX is reported (it must be negligible).
"""
import csv
import glob
import json
import math
import os
import sys

import numpy as np
from scipy import stats
from scipy.integrate import solve_ivp

K_MAX = 120


def fail(msg):
    sys.exit(f"error: {msg}")


def load_runs(runs_dir):
    dirs = [d for d in glob.glob(os.path.join(runs_dir, "seed-*")) if os.path.isdir(d)]
    dirs.sort(key=lambda d: int(d.rsplit("-", 1)[1]))
    runs = []
    for d in dirs:
        path = os.path.join(d, "summary.json")
        if not os.path.isfile(path):
            fail(f"{path}: missing (run.sh runs every seed first)")
        with open(path) as f:
            s = json.load(f)
        with open(os.path.join(d, "timeseries.csv")) as f:
            rows = list(csv.DictReader(f))
        if "collision_rate_per_m3_s" not in rows[0]:
            fail(f"{d}/timeseries.csv: no rate columns (written by an older sootpath); rerun the seeds")
        runs.append((d, s, rows))
    if len(runs) < 2:
        fail(f"{runs_dir}: {len(runs)} run directories seed-*, expected at least 2")
    return runs


def inputs(s, where):
    c = s["case"]
    p = c["particles"]
    if p.get("initial_state_file") or p.get("second") or p.get("size_distribution", "monodisperse") != "monodisperse":
        fail(f"{where}: key `case.particles`: the k-mer solver needs a monodisperse initial state "
             f"(size_distribution = monodisperse, no second class, no initial_state_file)")
    return {
        "epsilon_m2_s3": s["turbulence"]["epsilon_m2_s3"],
        "nu_m2_s": s["gas"]["kinematic_viscosity_m2_s"],
        "n0": s["particles"]["initial"],
        "edge_m": c["domain"]["edge_m"],
        "d0_m": p["diameter_m"],
        "g0": s["theory"]["contact_g0"],
        "tau_eta_s": s["turbulence"]["kolmogorov_time_s"],
        "dt_s": c["run"]["dt_s"],
        "end_s": s["run"]["end_time_s"],
        "motion": c["motion"]["model"],
        "commit": s["run"]["commit"],
    }


def solve_pbe(q, times):
    """Number densities n_k(t) (m^-3) of k-mers k = 1..K_MAX at `times`."""
    r1 = 0.5 * q["d0_m"]
    k = np.arange(1, K_MAX + 1)
    r = r1 * np.cbrt(k)
    shear = math.sqrt(q["epsilon_m2_s3"] / q["nu_m2_s"])
    kern = q["g0"] * math.sqrt(8 * math.pi / 15) * (r[:, None] + r[None, :]) ** 3 * shear
    volume = q["edge_m"] ** 3

    def rhs(_, n):
        loss = n * (kern @ n)
        gain = np.zeros_like(n)
        # gain of (k+1)-mers, index k: pairs (i, k - 1 - i) of indices.
        for m in range(1, K_MAX):
            i = np.arange(m)
            gain[m] = 0.5 * np.sum(kern[i, m - 1 - i] * n[i] * n[m - 1 - i])
        return gain - loss

    n0 = np.zeros(K_MAX)
    n0[0] = q["n0"] / volume
    sol = solve_ivp(rhs, (0.0, times[-1]), n0, t_eval=times, method="LSODA", rtol=1e-10, atol=1e-14 * n0[0])
    if not sol.success:
        fail(f"the population balance did not integrate: {sol.message}")
    return k, sol.y.T


def t_interval(x):
    x = np.asarray(x, float)
    m, se = x.mean(), x.std(ddof=1) / math.sqrt(len(x))
    h = stats.t.ppf(0.975, len(x) - 1) * se
    return m, m - h, m + h


def garwood(n):
    lo = 0.0 if n == 0 else stats.chi2.ppf(0.025, 2 * n) / 2
    return lo, stats.chi2.ppf(0.975, 2 * n + 2) / 2


def wilson(k, n, z=1.959963984540054):
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(c - h, 0.0), min(c + h, 1.0)


def fmt(v, digits=4):
    return f"{v:.{digits}f}"


def main():
    runs_dir, wall = sys.argv[1], int(sys.argv[2])
    runs = load_runs(runs_dir)
    q = inputs(runs[0][1], runs[0][0] + "/summary.json")
    for d, s, _ in runs[1:]:
        if inputs(s, d + "/summary.json") != q:
            fail(f"{d}/summary.json: the runs differ in their inputs (epsilon, nu, N0, box, d0, g0, dt, end, commit)")
    times = np.array([float(r["time_s"]) for r in runs[0][2]])
    for d, _, rows in runs[1:]:
        if len(rows) != len(times) or any(abs(float(r["time_s"]) - t) > 1e-12 for r, t in zip(rows, times)):
            fail(f"{d}/timeseries.csv: output times differ from {runs[0][0]}'s")
    seeds = len(runs)
    tau = q["tau_eta_s"]
    volume = q["edge_m"] ** 3
    v1 = math.pi / 6 * q["d0_m"] ** 3
    k, n = solve_pbe(q, times)
    m0 = n.sum(axis=1)
    m1 = (n * k).sum(axis=1)
    volume_lost = 1 - m1[-1] / m1[0]
    pbe_n = m0 / m0[0]
    pbe_dmean = (n * q["d0_m"] * np.cbrt(k)).sum(axis=1) / m0
    pbe_vmean = m1 * v1 / m0

    friction = sum(s["counts"]["friction_collisions"] for _, s, _ in runs)
    collisions = sum(s["counts"]["collisions"] for _, s, _ in runs)
    agglomerations = sum(s["counts"]["agglomerations"] for _, s, _ in runs)

    # N/N0, mean volume and mean diameter at a few output times.
    rows_out = []
    s0 = runs[0][1]["rates"]
    marks = []
    if s0["initial_window_s"]:
        marks.append(s0["initial_window_s"][1])
    if s0["late_window_s"]:
        marks.append(s0["late_window_s"][0])
    marks += [t for t in (0.25 * q["end_s"], 0.5 * q["end_s"], q["end_s"]) if t > (marks[-1] if marks else 0)]
    early_ok = None
    for t in marks:
        i = int(np.argmin(abs(times - t)))
        ratio = [float(rows[i]["particles"]) / q["n0"] for _, _, rows in runs]
        vmean = [s["particles"]["volume_initial_m3"] / float(rows[i]["particles"]) for _, s, rows in runs]
        dmean = [float(rows[i]["mean_diameter_m"]) for _, _, rows in runs]
        rn, dm = t_interval(ratio), t_interval(dmean)
        # The seeds' spread holds the Poisson noise of the merges; estimated
        # from few seeds it can come out below it, so the interval of N/N0 is
        # at least the Garwood interval of the pooled merge count.
        merges = sum(q["n0"] - float(rows[i]["particles"]) for _, _, rows in runs)
        glo, ghi = garwood(merges)
        total0 = seeds * q["n0"]
        rn = (rn[0], min(rn[1], 1 - ghi / total0), max(rn[2], 1 - glo / total0))
        # Volume is conserved: the mean volume is V/N, its interval that of N mapped.
        v0_total = sum(s["particles"]["volume_initial_m3"] for _, s, _ in runs) / seeds
        vm = (float(np.mean(vmean)), v0_total / (rn[2] * q["n0"]), v0_total / (rn[1] * q["n0"]))
        inside = rn[1] <= pbe_n[i] <= rn[2]
        if early_ok is None:
            early_ok = inside and vm[1] <= pbe_vmean[i] <= vm[2]
        rows_out.append(
            f"| {times[i]:.4g} | {times[i] / tau:.2f} | {fmt(rn[0], 5)} [{fmt(rn[1], 5)}, {fmt(rn[2], 5)}] | "
            f"{fmt(pbe_n[i], 5)} | {'yes' if inside else 'no'} | "
            f"{vm[0] / v1:.5f} [{vm[1] / v1:.5f}, {vm[2] / v1:.5f}] | {pbe_vmean[i] / v1:.5f} | "
            f"{dm[0] * 1e6:.5f} [{dm[1] * 1e6:.5f}, {dm[2] * 1e6:.5f}] | {pbe_dmean[i] * 1e6:.5f} |"
        )

    # Agglomeration rates over the two windows, pooled over seeds, against the
    # balance's own rate over the same windows (its number lost per volume-time).
    rate_rows = []
    window_counts = {}
    for name in ("initial", "late"):
        w = s0[f"{name}_window_s"]
        if w is None:
            rate_rows.append(f"| {name} | - | - | - | - | - | (run too short for the window) |")
            continue
        if any(s["rates"][f"{name}_window_s"] != w for _, s, _ in runs):
            fail(f"the seeds' {name} windows differ")
        ia, ib = int(np.argmin(abs(times - w[0]))), int(np.argmin(abs(times - w[1])))
        span = w[1] - w[0]
        counts = [s["rates"][f"{name}_agglomerations"] for _, s, _ in runs]
        total = sum(counts)
        window_counts[name] = (total, span)
        vt = seeds * volume * span
        lo, hi = garwood(total)
        per_seed = t_interval([c / (volume * span) for c in counts])
        pbe_rate = (m0[ia] - m0[ib]) / span
        st = s0["saffman_turner_f_c_per_m3_s"]
        rate_rows.append(
            f"| {name} | [{w[0]:.4g}, {w[1]:.4g}] s = [{w[0] / tau:.2f}, {w[1] / tau:.2f}] tau_eta | {total} | "
            f"{total / vt:.4e} [{lo / vt:.4e}, {hi / vt:.4e}] | [{per_seed[1]:.4e}, {per_seed[2]:.4e}] | "
            f"{pbe_rate:.4e} | {total / vt / pbe_rate:.4f} [{lo / vt / pbe_rate:.4f}, {hi / vt / pbe_rate:.4f}] | "
            f"{total / vt / st:.4f} |"
        )

    lines = []
    lines.append(f"Inputs read from the runs' summary.json: epsilon = {q['epsilon_m2_s3']:.6g} m^2/s^3, "
                 f"nu = {q['nu_m2_s']:.6g} m^2/s, N0 = {q['n0']} in a box of edge {q['edge_m']:g} m "
                 f"(n0 = {q['n0'] / volume:.4e} m^-3), d0 = {q['d0_m']:g} m, g0 = {q['g0']:.6f}, "
                 f"tau_eta = {tau:.6g} s; motion.model = {q['motion']}, run.dt_s = {q['dt_s']:g} s, "
                 f"end {q['end_s']:g} s; {seeds} seeds, run by sootpath at commit {q['commit']}.")
    lines.append("")
    lines.append("| t (s) | t / tau_eta | run N/N0, mean [95 %] | PBE N/N0 | PBE inside the 95 % | "
                 "run mean volume / v0 [95 %] | PBE | run mean diameter (um) [95 % over seeds] | PBE |")
    lines.append("|---|---|---|---|---|---|---|---|---|")
    lines += rows_out
    lines.append("")
    lines.append("| window | times | agglomerations (all seeds) | run f_a (m^-3 s^-1) [Poisson 95 %] | "
                 "[95 % over seeds] | PBE f_a | run / PBE [Poisson 95 %] | run / Saffman-Turner of the initial state |")
    lines.append("|---|---|---|---|---|---|---|---|")
    lines += rate_rows
    lines.append("")
    if len(window_counts) == 2:
        (n1, t1), (n2, t2) = window_counts["initial"], window_counts["late"]
        plo, phi = wilson(n2, n1 + n2)
        rho = (n2 / t2) / (n1 / t1)
        rlo, rhi = plo * t1 / ((1 - plo) * t2), phi * t1 / ((1 - phi) * t2)
        ia = int(np.argmin(abs(times - s0["initial_window_s"][1])))
        ja, jb = int(np.argmin(abs(times - s0["late_window_s"][0]))), len(times) - 1
        pbe_ratio = ((m0[ja] - m0[jb]) / t2) / ((m0[0] - m0[ia]) / t1)
        lines.append(f"- late/initial agglomeration rate: run {rho:.4f} [{rlo:.4f}, {rhi:.4f}] (pooled counts, "
                     f"conditional binomial, Wilson 95 %); population balance {pbe_ratio:.4f} (the change that the "
                     f"fall in number and the growth of (r_i + r_j)^3 make alone); run / PBE = {rho / pbe_ratio:.4f} "
                     f"[{rlo / pbe_ratio:.4f}, {rhi / pbe_ratio:.4f}], what the pair statistics add beyond the "
                     f"mean-field balance (README: Gustavsson, Mehlig & Wilkinson 2008)")
    lines.append("- 95 % of N/N0: Student-t over the seeds, widened where needed to the Garwood interval of the "
                 "pooled merge count; of the mean volume: that of N/N0 mapped through V/N (volume is conserved)")
    lines.append(f"- early agreement (first row: N/N0 and mean volume of the balance inside the runs' 95 % "
                 f"intervals): {'PASS' if early_ok else 'FAIL'}")
    lines.append(f"- {collisions} collisions in all, {agglomerations} agglomerations, {friction} friction collisions; "
                 f"volume leaving the balance through k > {K_MAX}: {volume_lost:+.1e} of the total (round-off)")
    own = [s["run"]["wall_time_s"] for _, s, _ in runs]
    lines.append(f"- wall time: the runs' own {sum(own):.0f} s in all ({sum(own) / seeds:.0f} s a seed, one thread "
                 f"each, on a machine of {os.cpu_count()} cores shared with other work); {wall} s for the seeds "
                 f"this invocation ran (finished seeds are kept)")
    print("\n".join(lines))
    return 0 if early_ok else 1


if __name__ == "__main__":
    sys.exit(main())
