"""Which mechanism brings a pair together fastest, for equal diameters d
and for d and 1.5 d, over the paper's range (docs/model.md section 10): the Saffman-Turner,
settling and Brownian (Fuchs, steady) kernels, m^3/s, with epsilon from the
analytic pipe estimate of `sootpath turbulence`.
Usage: python3 dominance.py SOOTPATH_BIN CASE  (prints a Markdown table)"""

import math
import subprocess
import sys

sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.abspath(__file__)))
import kernels as k  # noqa: E402

binary, case = sys.argv[1], sys.argv[2]


def air(t):
    # docs/model.md section 1: ideal gas, Sutherland viscosity and mean free path.
    rho = 101325 * 0.028964 / (8.314462 * t)
    mu = 1.458e-6 * t ** 1.5 / (t + 110.4)
    lam = 0.0665e-6 * (t / 293.15) * (1 + 110.4 / 293.15) / (1 + 110.4 / t)
    return {"temperature_k": t, "dynamic_viscosity_pa_s": mu, "kinematic_viscosity_m2_s": mu / rho,
            "mean_free_path_m": lam}


def epsilon(v, t):
    out = subprocess.run([binary, "turbulence", case, "--set", f"gas.velocity_m_s={v}",
                          "--set", f"gas.temperature_k={t}"], capture_output=True, text=True, check=True)
    for line in out.stdout.splitlines():
        if line.startswith("epsilon"):
            return float(line.split()[1])
    raise SystemExit("no epsilon in `sootpath turbulence` output")


rho = 2250.0
print("| d, um | v, m/s | T, K | equal: Saffman-Turner | equal: Brownian | d, 1.5 d: Saffman-Turner | d, 1.5 d: settling | d, 1.5 d: Brownian | largest, equal | largest, d and 1.5 d |")
print("|---|---|---|---|---|---|---|---|---|---|")
for t in (293.15, 773.15):
    gas = air(t)
    for v in (0.5, 2.0, 3.0):
        eps = epsilon(v, t)
        shear = math.sqrt(eps / gas["kinematic_viscosity_m2_s"])
        for d in (2e-6, 5e-6, 9e-6):
            def st(a, b):
                return math.sqrt(8 * math.pi / 15) * (0.5 * (a + b)) ** 3 * shear
            d2 = 1.5 * d
            gr = math.pi * (0.5 * (d + d2)) ** 2 * abs(k.terminal(gas, rho, d2, 9.81) - k.terminal(gas, rho, d, 9.81))
            eq = {"Saffman-Turner": st(d, d), "Brownian": k.fuchs(gas, rho, d, d)}
            un = {"Saffman-Turner": st(d, d2), "settling": gr, "Brownian": k.fuchs(gas, rho, d, d2)}
            print(f"| {d * 1e6:g} | {v:g} | {t:g} | {eq['Saffman-Turner']:.2e} | {eq['Brownian']:.2e} | "
                  f"{un['Saffman-Turner']:.2e} | {un['settling']:.2e} | {un['Brownian']:.2e} | "
                  f"{max(eq, key=eq.get)} | {max(un, key=un.get)} |")
