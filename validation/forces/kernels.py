"""Textbook kernels of settling and Brownian coagulation, written here from
their sources and independent of sootpath's own code (docs/model.md
section 10), and the expected counts of the points of validation/forces.

  settling: pi (r1 + r2)^2 |v1 - v2| (collision efficiency 1), v = tau_p g
            at the terminal slip (Cunningham, Schiller-Naumann);
  brownian: Fuchs's transition-regime kernel (Seinfeld & Pandis, Table 13.1)
            times Smoluchowski's transient 1 + R / (pi D12 t)^1/2;
  turbulent: Saffman-Turner (8 pi / 15)^1/2 R^3 (eps / nu)^1/2.
Gas properties are read from each run's summary.json (they follow the
model's docs/model.md section 1 and are checked elsewhere)."""

import math

K_B = 1.380649e-23


def cunningham(d, lam):
    kn = 2 * lam / d
    return 1 + kn * (1.257 + 0.4 * math.exp(-1.1 / kn))


def tau_p(gas, rho, d, slip):
    re = slip * d / gas["kinematic_viscosity_m2_s"]
    f = 1 + 0.15 * re ** 0.687
    return rho * d * d * cunningham(d, gas["mean_free_path_m"]) / (18 * gas["dynamic_viscosity_pa_s"] * f)


def terminal(gas, rho, d, g):
    v = tau_p(gas, rho, d, 0.0) * g
    for _ in range(200):
        v = tau_p(gas, rho, d, v) * g
    return v


def diffusivity(gas, rho, d):
    # Stokes-Einstein: k T C_c / (3 pi mu d).
    return K_B * gas["temperature_k"] * cunningham(d, gas["mean_free_path_m"]) / (
        3 * math.pi * gas["dynamic_viscosity_pa_s"] * d)


def fuchs(gas, rho, d1, d2):
    t = gas["temperature_k"]
    c2 = g2 = 0.0
    for d in (d1, d2):
        m = rho * math.pi / 6 * d ** 3
        c = math.sqrt(8 * K_B * t / (math.pi * m))
        l = 8 * diffusivity(gas, rho, d) / (math.pi * c)
        g = ((d + l) ** 3 - (d * d + l * l) ** 1.5) / (3 * d * l) - d
        c2 += c * c
        g2 += g * g
    dd = d1 + d2
    sd = diffusivity(gas, rho, d1) + diffusivity(gas, rho, d2)
    beta = 1 / (dd / (dd + 2 * math.sqrt(g2)) + 8 * sd / (math.sqrt(c2) * dd))
    return 2 * math.pi * sd * dd * beta


def classes(diameters, bins=200):
    """(diameter, count) classes: exact for few sizes, log bins otherwise."""
    distinct = sorted(set(diameters))
    if len(distinct) <= bins:
        return [(d, diameters.count(d)) for d in distinct]
    lo, hi = math.log(min(diameters)), math.log(max(diameters))
    w = (hi - lo) / bins
    s, n = [0.0] * bins, [0] * bins
    for d in diameters:
        k = min(int((math.log(d) - lo) / w), bins - 1)
        s[k] += d
        n[k] += 1
    return [(s[k] / n[k], n[k]) for k in range(bins) if n[k]]


def pair_sum(cls, kernel):
    total = 0.0
    for a, (da, na) in enumerate(cls):
        total += 0.5 * na * (na - 1) * kernel(da, da)
        for db, nb in cls[a + 1:]:
            total += na * nb * kernel(da, db)
    return total
