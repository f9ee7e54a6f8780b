"""Reads a sootpath dns field file (docs/dns.md section 6) and prints, in
markdown, what the field is: energy spectrum in Kolmogorov units beside
Pope's model spectrum, dissipation from the spectrum beside the forcing's
power, isotropy of the components. Written from docs/dns.md alone (layout:
two header lines, then little-endian f64: time, then per component the
half spectrum (jy, kz, jx) as re, im pairs)."""
import json, sys

try:
    import numpy as np
except ImportError:
    from pyenv import rerun_in_venv
    rerun_in_venv(["numpy"])
from pope import fit_constants, pope

path = sys.argv[1]
raw = open(path, "rb").read()
first = raw.index(b"\n")
second = raw.index(b"\n", first + 1)
header = json.loads(raw[first + 1:second])
setup, report = header["setup"], header["report"]
n, L, nu, P = setup["grid"], setup["edge_m"], setup["nu_m2_s"], setup["epsilon_m2_s3"]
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
eta = (nu**3 / eps) ** 0.25
comps = [0.5 * (w * np.abs(u[i]) ** 2).sum() for i in range(3)]
shell = np.rint(kmag / k0).astype(int)
E = np.bincount(shell.ravel(), weights=e_mode.ravel()) / k0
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
