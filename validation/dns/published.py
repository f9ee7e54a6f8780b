"""Sets the ghost-particle kernels of kernel.sh beside the DNS-fitted
parameterization of Ayala, Rosa & Wang (2008, New J. Phys. 10, 075016) as
implemented in the PyPI package particula (used as an independent oracle:
called, not copied). Per run: g(R) at contact, <|w_r|> in R/tau_eta and
Gamma/Gamma_ST, ours (95 % intervals) and Ayala's, evaluated at the run's
own R, tau_p, settling speed and the dns field's achieved eta, tau_eta,
eps and Re_lambda. Prints markdown. Usage: python3 published.py DIR LABEL
(installs particula into ${DNS_WORK:-/tmp}/pvenv when it is missing)."""
import json, math, os, sys

try:
    import numpy as np
    import particula
    from particula import gas
    from particula.dynamics.coagulation.turbulent_dns_kernel.g12_radial_distribution_ao2008 import (
        get_g12_radial_distribution_ao2008)
    from particula.dynamics.coagulation.turbulent_dns_kernel.radial_velocity_module import (
        get_radial_relative_velocity_dz2002)
    from particula.dynamics.coagulation.turbulent_dns_kernel.sigma_relative_velocity_ao2008 import (
        get_relative_velocity_variance)
except ImportError:
    from pyenv import rerun_in_venv
    rerun_in_venv(["particula==0.2.10"])

d, label = sys.argv[1], sys.argv[2]
A = np.array


def ayala(s):
    """Ayala 2008 (particula) for one run's like pair: (g, <|w_r|>, St, Sv, C1)."""
    dns, k = s["dns"], s["kernel"]
    eta, tau_k, eps, re = dns["kolmogorov_length_m"], dns["kolmogorov_time_s"], dns["epsilon_m2_s3"], dns["re_lambda"]
    nu = eta ** 2 / tau_k          # eta = (nu^3/eps)^1/4, tau = (nu/eps)^1/2
    v_k = eta / tau_k
    size = s["forces"]["per_size"][0]
    # tau_p at the terminal slip (Schiller-Naumann) and v_t = tau_p |g| (docs/model.md section 10);
    # tracers and gravity-free runs: a vanishing tau_p and v_t (particula wants them > 0).
    tracer = s["case"]["motion"].get("tracer", False)
    tau_p = 1e-9 * tau_k if tracer else size["relaxation_time_s"]
    v_t = max(size["settling_speed_m_s"], 1e-12) if not tracer else 1e-12
    R = k["contact_distance_m"]
    a = R / 2                      # particula takes radii; its collision radius is a1 + a2 = R
    st = tau_p / tau_k
    a_o = gas.get_normalized_accel_variance_ao2008(re)        # Ayala's a_o(Re_lambda)
    u = gas.get_fluid_rms_velocity(re, nu, eps)               # = (2k/3)^1/2 with our Re_lambda
    lam = u * math.sqrt(15 * nu / eps)                        # Taylor microscale (see docs/dns.md 7)
    L_e = gas.get_eulerian_integral_length(u, eps)
    T_L = gas.get_lagrangian_integral_time(u, eps)
    tau_T = gas.get_lagrangian_taylor_microscale_time(tau_k, re, a_o)
    # Ayala's sigma^2 (its bi-exponential f2(R) and d1, d2, e1, e2) needs beta = 2^1/2 lambda / L_e
    # below 2^-1/2, i.e. L_e > 2 lambda: with L_e = u'^3/(2 eps), Re_lambda > 60; the field's own
    # integral scale is given beside it. Below, Ayala's <|w_r|> (and so its Gamma) is undefined.
    beta = math.sqrt(2) * lam / L_e
    beta_field = math.sqrt(2) * lam / dns["integral_scale_m"]
    wr = None
    if 2 * beta ** 2 < 1:
        sigma2 = get_relative_velocity_variance(u, A([[R]]), A([tau_p]), A([v_t]), lam, L_e, T_L, tau_T)[0, 0]
        # Dodin-Elperin's f(b) at b = 0 exactly is evaluated as 1/2 by particula (its limit is 1):
        # a second tau_p 1e-9 apart gives the like-pair limit, sqrt(2/pi) sigma.
        wr = get_radial_relative_velocity_dz2002(math.sqrt(sigma2), A([tau_p, tau_p * (1 + 1e-9)]))[0, 1]
    g_on = any(s["forces"]["gravity_m_s2"])
    g = get_g12_radial_distribution_ao2008(A([a]), A([st]), eta, re, a_o, v_k, tau_k)[0, 0] if g_on else None
    c1 = math.log(g) / math.log(eta / R) if g_on else None
    return g, wr, st, v_t / v_k, c1, beta, beta_field


def blocks(run_dir, t0):
    """The 95 % half-width, relative, of the mean contact rate over 4 blocks of the window, from
    timeseries.csv's contacts per output interval: a check on the batch-means interval where the
    rate swings slowly (settling ghosts). t(3) = 3.182."""
    import csv
    rows = list(csv.DictReader(open(os.path.join(run_dir, "timeseries.csv"))))
    t = [float(r["time_s"]) for r in rows]
    step = t[1] - t[0]
    c = [int(r["collisions_interval"]) for r, ti in zip(rows, t) if ti - step >= t0 - 1e-9]
    n = len(c) // 4
    b = [sum(c[len(c) - (4 - i) * n:len(c) - (3 - i) * n]) for i in range(4)]
    m = sum(b) / 4
    sd = math.sqrt(sum((x - m) ** 2 for x in b) / 3)
    return 3.182 * sd / 2 / m


def cell(v, ci=None, scale=1.0):
    if v is None:
        return "-"
    return f"{v / scale:.3f}" + (f" [{ci[0] / scale:.3f}, {ci[1] / scale:.3f}]" if ci else "")


def ratio(a, b):
    return "-" if a is None or b is None else f"{a / b:.2f}"


rows = []
for name in sorted(os.listdir(d)):
    p = os.path.join(d, name, "summary.json")
    if name.startswith("dns") and os.path.isfile(p):
        rows.append((name, json.load(open(p))))
rows.sort(key=lambda r: 0.0 if r[0].endswith("tracer") else float(r[0].split("-st")[-1]))
print(f"\n## Beside Ayala, Rosa & Wang 2008 (published.py, particula {particula.__version__})\n")
print("Ayala's parameterization at each run's R, tau_p (St), settling speed v_t and the field's eta, tau_eta, eps, "
      "Re_lambda; a_o from Ayala's a_o(Re_lambda); u' = (Re_lambda^1/2 v_k) / 15^1/4, L_e = u'^3/(2 eps), "
      "T_L = u'^2/eps (Ayala's definitions). g(R) of Ayala needs gravity (C1 = y(St)/(|g|/a_k)^f3), so it is "
      "'-' in a run without gravity, and so is its kernel. Ayala's <abs(w_r)> "
      "(sigma^2 of its Part 2 theory, Dodin-Elperin at equal tau_p) needs beta = 2^1/2 lambda/L_e < 2^-1/2: "
      "'-' where it is not (every Re_lambda below 60 with Ayala's L_e), and so is its kernel. Ours/Ayala in the "
      "ratio columns; ours with 95 % batch-means intervals (the counted kernel's too); '4 blocks': the 95 % "
      "half-width of the counted rate from 4 blocks of the window (timeseries.csv), a check where the rate "
      "swings slowly.\n")
print("| run | window s | St (tau_p at v_t) | Sv = v_t/v_k | beta (Ayala's L_e; field's L) | C1 | g(R) ours | g Ayala | ratio "
      "| <abs(w_r)>/(R/tau_eta) ours | Ayala | ratio | Gamma/Gamma_ST counted ours | 4 blocks +- | kinematic ours | Ayala | ratio |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for name, s in rows:
    k, dns = s["kernel"], s["dns"]
    g, wr, st, sv, c1, beta, beta_field = ayala(s)
    R, tau_k, gst = k["contact_distance_m"], dns["kolmogorov_time_s"], k["saffman_turner_gamma_m3_s"]
    u = R / tau_k
    ours_wr = k["mean_abs_radial_velocity_m_s"]
    gam = 2 * math.pi * R ** 2 * wr * g if g is not None and wr is not None else None
    ours_gam = k["gamma_m3_s"]
    w0 = k["start_time_s"]
    print(f"| {name} | {w0:.2f}-{w0 + k['window_s']:.2f} | {st:.3f} | {sv:.2f} | {beta:.2f}; {beta_field:.2f} | {cell(c1)} | {cell(k['g_contact'], k['g_contact_ci95'])} | {cell(g)} "
          f"| {ratio(k['g_contact'], g)} | {cell(ours_wr, k['mean_abs_radial_velocity_m_s_ci95'], u)} "
          f"| {cell(wr, None, u)} | {ratio(ours_wr, wr)} "
          f"| {cell(ours_gam, k.get('gamma_m3_s_batch_ci95'), gst)} | {100 * blocks(os.path.join(d, name), w0):.0f} % "
          f"| {cell(k['kinematic_gamma_m3_s'], k['kinematic_gamma_m3_s_ci95'], gst)} "
          f"| {cell(gam, None, gst)} | {ratio(ours_gam, gam)} |")
