"""The table of validation/forces/run.sh: each point's mean count per run
beside the count its kernel gives (kernels.py). Usage: tabulate.py WORK ELAPSED SCALE"""

import csv
import glob
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import kernels as k  # noqa: E402

work, elapsed, scale = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])


def runs(name):
    return sorted(glob.glob(f"{work}/{name}-[0-9]*"), key=lambda p: int(p.rsplit("-", 1)[1]))


def summary(run):
    return json.load(open(f"{run}/summary.json"))


def rows(run, f):
    with open(f"{run}/{f}") as fh:
        return list(csv.DictReader(fh))


def g_norm(s):
    return math.sqrt(sum(c * c for c in s["case"]["forces"]["gravity_m_s2"]))


def contact_g0(diameters, volume):
    phi = sum(math.pi / 6 * d ** 3 for d in diameters) / volume
    return (1 - phi / 2) / (1 - phi) ** 3


def settling_expected(run):
    s = summary(run)
    p, gas = s["case"]["particles"], s["gas"]
    rho, g = p["density_kg_m3"], g_norm(s)
    d1, n1 = p["diameter_m"], p["count"]
    d2, n2 = p.get("second", {}).get("diameter_m", d1), p.get("second", {}).get("count", 0)
    v = s["case"]["domain"]["edge_m"] ** 3
    t = s["run"]["end_time_s"]
    r = 0.5 * (d1 + d2)
    dv = abs(k.terminal(gas, rho, d1, g) - k.terminal(gas, rho, d2, g))
    return n1 * n2 * math.pi * r * r * dv * t / v


def brownian_expected(run):
    """Monodisperse absorbing pairs, with the transient, over the intervals
    of timeseries.csv at the mean particle count of each (the pairs that
    merging removes)."""
    s = summary(run)
    p, gas = s["case"]["particles"], s["gas"]
    rho, d, n0 = p["density_kg_m3"], p["diameter_m"], p["count"]
    v = s["case"]["domain"]["edge_m"] ** 3
    kern = k.fuchs(gas, rho, d, d)
    d12 = 2 * k.diffusivity(gas, rho, d)
    g0 = contact_g0([d] * n0, v)

    def big_g(t):
        return t + 2 * d * math.sqrt(t / (math.pi * d12))

    ts = rows(run, "timeseries.csv")
    total = 0.0
    for a, b in zip(ts, ts[1:]):
        n = 0.5 * (int(a["particles"]) + int(b["particles"]))
        total += 0.5 * n * (n - 1) * kern * g0 * (big_g(float(b["time_s"])) - big_g(float(a["time_s"]))) / v
    return total


def thermal_variance_ratio(run):
    """Velocity variance of the untouched particles over k T / m."""
    s = summary(run)
    p, gas = s["case"]["particles"], s["gas"]
    m = p["density_kg_m3"] * math.pi / 6 * p["diameter_m"] ** 3
    vs = [float(r[c]) for r in rows(run, "particles.csv") if r["fate"] == "untouched"
          for c in ("vx_m_s", "vy_m_s", "vz_m_s")]
    return sum(x * x for x in vs) / len(vs) / (k.K_B * gas["temperature_k"] / m), len(vs)


def combo_expected(run):
    """Saffman-Turner, settling and Brownian (with its transient) counts of
    the run's initial population."""
    s = summary(run)
    p, gas = s["case"]["particles"], s["gas"]
    rho = p["density_kg_m3"]
    d = [float(r["initial_diameter_m"]) for r in rows(run, "particles.csv")]
    v = s["case"]["domain"]["edge_m"] ** 3
    t = s["run"]["end_time_s"]
    g0 = contact_g0(d, v)
    cls = k.classes(d)
    shear = math.sqrt(s["turbulence"]["epsilon_m2_s3"] / gas["kinematic_viscosity_m2_s"])
    st = k.pair_sum(cls, lambda a, b: math.sqrt(8 * math.pi / 15) * (0.5 * (a + b)) ** 3 * shear)
    vt = {dd: k.terminal(gas, rho, dd, 9.81) for dd, _ in cls}
    gr = k.pair_sum(cls, lambda a, b: math.pi * (0.5 * (a + b)) ** 2 * abs(vt[a] - vt[b]))
    diff = {dd: k.diffusivity(gas, rho, dd) for dd, _ in cls}
    br = k.pair_sum(cls, lambda a, b: k.fuchs(gas, rho, a, b) * (
        1 + 2 * 0.5 * (a + b) / math.sqrt(math.pi * (diff[a] + diff[b]) * t)))
    return {name: x * g0 * t / v for name, x in
            [("turbulence", st), ("gravity", gr), ("brownian", br)]}


def stats(x):
    n = len(x)
    mean = sum(x) / n
    se = math.sqrt(sum((v - mean) ** 2 for v in x) / (n - 1) / n) if n > 1 else math.sqrt(mean)
    return n, mean, se


print("| point | seeds | mean collisions per run | standard error | expected | ratio | tolerance (3 SE / expected) | verdict |")
print("|---|---|---|---|---|---|---|---|")
notes = []
for name, expected in [("settle-a", settling_expected), ("settle-b", settling_expected),
                       ("settle-equal", settling_expected), ("brown-a", brownian_expected),
                       ("brown-b", brownian_expected)]:
    rs = runs(name)
    x = [summary(r)["counts"]["collisions"] for r in rs]
    n, mean, se = stats(x)
    exp = sum(expected(r) for r in rs) / n
    if exp == 0:
        ratio, tol, verdict = float("nan"), float("nan"), "PASS" if mean == 0 else "FAIL"
    else:
        # With one seed (or identical counts) the Poisson error of the count.
        se = max(se, math.sqrt(mean / n)) if n == 1 else se
        ratio, tol = mean / exp, 3 * se / exp
        verdict = "PASS" if abs(mean - exp) <= 3 * se else "FAIL"
    print(f"| {name} | {n} | {mean:.1f} | {se:.1f} | {exp:.1f} | {ratio:.4f} | {tol:.4f} | {verdict} |")
    if name.startswith("brown"):
        ratios = [thermal_variance_ratio(r) for r in rs]
        var = sum(r * m for r, m in ratios) / sum(m for _, m in ratios)
        comps = sum(m for _, m in ratios)
        notes.append(f"{name}: velocity variance of the untouched particles at the end / (k T / m) = "
                     f"{var:.4f} over {comps} components (standard error {math.sqrt(2 / comps):.4f})")
    if name.startswith("settle") or name.startswith("brown"):
        s = summary(rs[0])
        conv = mean / s["particles"]["initial"]
        notes.append(f"{name}: {s['case']['particles']['count']} + "
                     f"{s['case']['particles'].get('second', {}).get('count', 0)} particles, "
                     f"{s['gas']['temperature_k']} K, collisions per initial particle {conv:.4f}")

def depletion(run):
    """Mean of (N(t) / N0)^2 over the run from timeseries.csv: merging
    removes pairs, and the kernels' counts are for the initial population."""
    ts = rows(run, "timeseries.csv")
    n0, t_end = int(ts[0]["particles"]), float(ts[-1]["time_s"])
    acc = 0.0
    for a, b in zip(ts, ts[1:]):
        n = 0.5 * (int(a["particles"]) + int(b["particles"]))
        acc += (n / n0) ** 2 * (float(b["time_s"]) - float(a["time_s"]))
    return acc / t_end


def mean_norm(g, a_rms, samples=200000):
    """<|g - a|> for a an isotropic normal vector of rms magnitude a_rms
    (a fixed sample, so the table is repeatable)."""
    import random
    rng = random.Random(1)
    s = a_rms / math.sqrt(3)
    tot = 0.0
    for _ in range(samples):
        a = [rng.gauss(0, s) for _ in range(3)]
        tot += math.sqrt(a[0] ** 2 + a[1] ** 2 + (g - a[2]) ** 2)
    return tot / samples


print()
print("Three mechanisms, the paper's baseline (2 m/s, 20 C, 1 mm box, 50000 particles) with lognormal "
      "sizes (median 5 um, sigma_g 1.4), every contact merging, 0.01 s, dt = 1e-4 s. Each kernel's count "
      "is for the run's own initial population times the run's depletion factor (the mean of (N(t)/N0)^2). "
      "`textbook sum`: the kernels of the mechanisms on, added. `with the box drift`: the same with "
      "settling replaced by the drift of the box acceleration a_b of the correlated model (the large "
      "eddies' acceleration in the box frame, docs/correlated.md section 4), pi R^2 |dtau_p| <|g - a_b|> "
      "with a_b isotropic normal of the run's rms (g = 0 without gravity).")
print()
print("| point | seeds | mean collisions per run | standard error | depletion | Saffman-Turner | settling | Brownian | box drift (rms a_b, m/s^2) | textbook sum | measured / textbook | with the box drift | measured / with drift |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for name, which in [("combo-turbulence", ["turbulence"]), ("combo-gravity", ["gravity"]),
                    ("combo-brownian", ["brownian"]),
                    ("combo-all", ["turbulence", "gravity", "brownian"])]:
    rs = runs(name)
    x = [summary(r)["counts"]["collisions"] for r in rs]
    n, mean, se = stats(x)
    e = [combo_expected(r) for r in rs]
    dep = sum(depletion(r) for r in rs) / n
    avg = {key: dep * sum(v[key] for v in e) / n for key in e[0]}
    textbook = sum(avg[w] for w in which)
    field = summary(rs[0])["motion"]["field"]
    g = 9.81 if "gravity" in which else 0.0
    if field is not None:
        a_rms = field["box_acceleration_rms_m_s2"]
        # Settling counts scale with |dv| = |dtau_p| g in the Stokes regime.
        drift = avg["gravity"] * mean_norm(g, a_rms) / 9.81
        with_drift = textbook - (avg["gravity"] if g else 0.0) + drift
        drift_txt = f"{drift:.1f} ({a_rms:.3f})"
        wd_txt, ratio_wd = f"{with_drift:.1f}", f"{mean / with_drift:.3f}"
    else:
        drift_txt, wd_txt, ratio_wd = "-", "-", "-"
    print(f"| {name} | {n} | {mean:.1f} | {se:.1f} | {dep:.4f} | {avg['turbulence']:.1f} | "
          f"{avg['gravity']:.1f} | {avg['brownian']:.1f} | {drift_txt} | {textbook:.1f} | "
          f"{mean / textbook:.3f} | {wd_txt} | {ratio_wd} |")
print()
for line in notes:
    print(f"- {line}")
print(f"- seeds scale {scale}; {elapsed} s of wall time on {os.cpu_count()} cores")
