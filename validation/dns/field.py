"""Reads a sootpath dns field file (docs/dns.md section 6) and prints, in
markdown, what the field is: energy spectrum in Kolmogorov units beside
Pope's model spectrum, dissipation from the spectrum beside the forcing's
power, isotropy of the components. Written from docs/dns.md alone (layout:
two header lines, then little-endian f64: time, then per component the
half spectrum (jy, kz, jx) as re, im pairs).
Usage: python3 field.py FIELD             one snapshot
       python3 field.py FIELD FIELD ...   snapshots of one stationary flow
(snapshots.sh): each one's numbers, then their means with 95 % t-intervals
over the snapshots, and the mean spectrum beside Pope's model."""
import json, sys

try:
    import numpy as np
except ImportError:
    from pyenv import rerun_in_venv
    rerun_in_venv(["numpy"])
from pope import fit_constants, pope


def read(path):
    """The field's header and its numbers: k, dissipation, the component
    energies and the shell spectrum E (index: shell |n|, per unit k)."""
    raw = open(path, "rb").read()
    first = raw.index(b"\n")
    second = raw.index(b"\n", first + 1)
    header = json.loads(raw[first + 1:second])
    setup = header["setup"]
    n, L, nu = setup["grid"], setup["edge_m"], setup["nu_m2_s"]
    m = n // 2 + 1
    v = np.frombuffer(raw[second + 1:], dtype="<f8")
    c = v[1:].reshape(3, n, m, n, 2)
    u = c[..., 0] + 1j * c[..., 1]
    wrap = lambda j: np.where(j > n // 2, j - n, j)
    jy = wrap(np.arange(n))[:, None, None]
    kz = np.arange(m)[None, :, None]
    jx = wrap(np.arange(n))[None, None, :]
    w = np.where((kz == 0) | (kz == n // 2), 1.0, 2.0) * np.ones((n, m, n))
    k0 = 2 * np.pi / L
    kmag = k0 * np.sqrt(jx**2 + jy**2 + kz**2)
    e_mode = 0.5 * w * (np.abs(u) ** 2).sum(axis=0)
    k = e_mode.sum()
    eps = 2 * nu * (kmag**2 * e_mode).sum()
    comps = [0.5 * (w * np.abs(u[i]) ** 2).sum() for i in range(3)]
    shell = np.rint(kmag / k0).astype(int)
    E = np.bincount(shell.ravel(), weights=e_mode.ravel()) / k0
    return header, k, eps, comps, E


# Two-sided 95 % points of Student's t by degrees of freedom.
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262,
       10: 2.228, 11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131, 16: 2.120, 17: 2.110,
       18: 2.101, 19: 2.093, 20: 2.086}


def mean_ci(x, digits=3, fmt="f"):
    """Mean over the snapshots with its 95 % t-interval (the snapshots taken
    as independent: snapshots.sh spaces them by about 3 large-eddy times)."""
    x = np.asarray(x, dtype=float)
    h = T95[len(x) - 1] * x.std(ddof=1) / np.sqrt(len(x))
    m = x.mean()
    return f"{m:.{digits}{fmt}} [{m - h:.{digits}{fmt}}, {m + h:.{digits}{fmt}}]"


def many(paths):
    snaps = [read(p) for p in paths]
    setup = snaps[0][0]["setup"]
    n, L, nu, P = setup["grid"], setup["edge_m"], setup["nu_m2_s"], setup["epsilon_m2_s3"]
    for h, *_ in snaps:
        o = h["setup"]
        if (o["grid"], o["edge_m"], o["nu_m2_s"], o["epsilon_m2_s3"], o["seed"]) != \
                (n, L, nu, P, setup["seed"]):
            sys.exit("field.py: the snapshots are not of one setup (grid, edge, nu, eps, seed)")
    k0 = 2 * np.pi / L
    unit = setup["k_m2_s2"] / P  # the case's k/eps, the spin-up's unit
    print(f"{len(paths)} snapshots of one flow: grid {n}^3, edge {L:.4e} m, nu {nu:.4e} m^2/s, "
          f"P {P:.4e} m^2/s^3, seed {setup['seed']}; snapshot i is the field at the end of a spin-up "
          f"of its own length (the same seed, so the same trajectory).\n")
    print("| spin-up, s (k/eps of the case) | k, m^2/s^2 | 2 nu sum k^2 E / P | derivative skewness "
          "| <u^2>/<v^2>/<w^2> over their mean | Re_lambda of its window |\n|---|---|---|---|---|---|")
    ks, epss, skews, ratios = [], [], [], []
    for p, (h, k, eps, comps, E) in zip(paths, snaps):
        t = h["setup"]["spin_up_s"]
        r = [c / np.mean(comps) for c in comps]
        ks.append(k), epss.append(eps), skews.append(h["report"]["derivative_skewness"]), ratios.append(r)
        print(f"| {t:.3f} ({t / unit:.2f}) | {k:.4e} | {eps / P:.4f} | {skews[-1]:.3f} | "
              + " / ".join(f"{x:.3f}" for x in r) + f" | {h['report']['re_lambda']:.1f} |")
    ratios = np.array(ratios)
    print()
    print("Means over the snapshots, 95 % t-intervals over them in brackets:\n")
    print("| quantity | value |\n|---|---|")
    print(f"| snapshots; their times, s | {len(paths)}; "
          + ", ".join(f"{h['setup']['spin_up_s']:.3f}" for h, *_ in snaps) + " |")
    print(f"| k, m^2/s^2 | {mean_ci(ks, 3, 'e')} |")
    print(f"| 2 nu sum k^2 E / P | {mean_ci(np.array(epss) / P, 4)} |")
    print(f"| derivative skewness | {mean_ci(skews)} |")
    for i, c in enumerate("uvw"):
        print(f"| <{c}^2> over the mean of the three | {mean_ci(ratios[:, i])} |")
    print()
    E = np.mean([s[4] for s in snaps], axis=0)
    k, eps = np.mean(ks), np.mean(epss)
    eta = (nu**3 / eps) ** 0.25
    Lp = k**1.5 / eps
    cL, ceta = fit_constants(k, eps, nu)
    print(f"The mean spectrum beside Pope's model with his high-Re constants (c_L 6.78, c_eta 0.40), "
          f"and with c_L = {cL:.3f}, c_eta = {ceta:.3f} fitted to the mean k and 2 nu sum k^2 E "
          f"(L = k^1.5/eps = {Lp:.4e} m); k eta and the units at the mean dissipation. Last column: "
          f"the snapshots' DNS/fitted, lowest to highest.\n")
    print("| k eta | E / (eps nu^5)^1/4, DNS mean | Pope, high Re | DNS / it | Pope, fitted | DNS / it "
          "[95 %] | one snapshot's DNS / fitted |\n|---|---|---|---|---|---|---|")
    scale = (eps * nu**5) ** 0.25
    for s in range(1, len(E)):
        if s > (n - 1) // 3:
            break
        if s in (1, 2, 3, 4, 6, 8, 11, 16) or s == (n - 1) // 3:
            high = pope(s * k0, eps, nu, Lp) / scale
            fit = pope(s * k0, eps, nu, Lp, cL=cL, ceta=ceta) / scale
            each = [snap[4][s] / scale / fit for snap in snaps]
            print(f"| {s * k0 * eta:.3f} | {E[s] / scale:.4e} | {high:.4e} | {E[s] / scale / high:.3f} "
                  f"| {fit:.4e} | {mean_ci(each)} | {min(each):.3f}-{max(each):.3f} |")


paths = sys.argv[1:]
if len(paths) > 1:
    many(paths)
    sys.exit(0)
path = paths[0]
header, k, eps, comps, E = read(path)
setup, report = header["setup"], header["report"]
n, L, nu, P = setup["grid"], setup["edge_m"], setup["nu_m2_s"], setup["epsilon_m2_s3"]
k0 = 2 * np.pi / L
eta = (nu**3 / eps) ** 0.25
print(f"field {path}: grid {n}^3, edge {L:.4e} m, nu {nu:.4e} m^2/s, P {P:.4e} m^2/s^3\n")
print("| quantity | value |\n|---|---|")
print(f"| k of this snapshot, m^2/s^2 | {k:.4e} |")
print(f"| 2 nu sum k^2 E of this snapshot / P | {eps / P:.4f} |")
print(f"| window mean dissipation / P (summary) | {report['epsilon_m2_s3'] / P:.4f} |")
print(f"| Re_lambda (window) | {report['re_lambda']:.1f} |")
print(f"| k_max eta (window) | {report['kmax_eta']:.3f} |")
print(f"| derivative skewness (at release) | {report['derivative_skewness']:.3f} |")
print(f"| <u^2>/<v^2>/<w^2> over their mean | " + " / ".join(f"{x / np.mean(comps):.3f}" for x in comps) + " |")
print()
Lp = k**1.5 / eps
cL, ceta = fit_constants(k, eps, nu)
print(f"Pope's model with his high-Re constants (c_L 6.78, c_eta 0.40), and with c_L = {cL:.3f}, "
      f"c_eta = {ceta:.3f} fitted to this snapshot's k and 2 nu sum k^2 E (L = k^1.5/eps = {Lp:.4e} m).\n")
print("| k eta | E / (eps nu^5)^1/4, DNS | Pope, high Re | DNS / it | Pope, fitted | DNS / it |\n|---|---|---|---|---|---|")
scale = (eps * nu**5) ** 0.25
for s in range(1, len(E)):
    ke = s * k0 * eta
    # Shells past k_max are only the corners of the dealiased cube.
    if s > (n - 1) // 3:
        break
    if s in (1, 2, 3, 4, 6, 8, 11, 16) or s == (n - 1) // 3:
        high = pope(s * k0, eps, nu, Lp) / scale
        fit = pope(s * k0, eps, nu, Lp, cL=cL, ceta=ceta) / scale
        d = E[s] / scale
        print(f"| {ke:.3f} | {d:.4e} | {high:.4e} | {d / high:.3f} | {fit:.4e} | {d / fit:.3f} |")
