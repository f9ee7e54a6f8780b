"""Tabulates the kernel blocks of the runs of kernel.sh (docs/dns.md
section 8) in markdown: per run the Stokes number, contacts, counted and
kinematic Gamma over Saffman-Turner, g(R), <|w_r|> in Kolmogorov units,
kinematic over counted. Usage: python3 kernel.py DIR GRID"""
import json, math, os, sys

d, grid = sys.argv[1], sys.argv[2]
runs = []
for name in sorted(os.listdir(d)):
    p = os.path.join(d, name, "summary.json")
    if os.path.isfile(p):
        runs.append((name, json.load(open(p))))
def key(r):
    name = r[0]
    family = 0 if name.startswith("dns") else 1
    st = 0.0 if name.endswith("tracer") else float(name.split("-st")[-1])
    return (family, st)


runs.sort(key=key)


def pm(v, ci, scale=1.0, digits=3):
    if ci is None or v is None:
        return "-"
    lo, hi = ci
    return f"{v / scale:.{digits}f} [{lo / scale:.{digits}f}, {hi / scale:.{digits}f}]"


print(f"# Collision kernel of ghost particles: kernel-{grid} (validation/dns/kernel.sh)\n")
print("kernel-N: grid N^3 at k_max eta = 1 and d = 100 um; -dD: another diameter D (m); -kK: k_max eta = K.\n")
print("Baseline gas; particles of one size d = R; 95 % intervals in brackets (counted: exact Poisson; "
      "g, <|w_r|>, kinematic and the counted kernel's second interval: t-intervals of batch means, the wider of 20 time batches (merged into 10, 5 or 4 while their means stay correlated; tables made before cb7d85f: 20 batches only) and 20 pair groups). "
      "Saffman-Turner at the field's own dissipation (dns) or the case's (correlated).\n")
print("| run | St = tau_p/tau_eta | R/eta | Re_lambda | contacts | Gamma/Gamma_ST counted | Gamma/Gamma_ST kinematic "
      "| counted, batch-means interval | kinematic/counted | g(R) | <abs(w_r)> / (R/tau_eta) | wall s |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
rows = []
for name, s in runs:
    k = s["kernel"]
    dns = s.get("dns")
    tau_eta = dns["kolmogorov_time_s"] if dns else s["turbulence"]["kolmogorov_time_s"]
    eta = dns["kolmogorov_length_m"] if dns else s["turbulence"]["kolmogorov_length_m"]
    tracer = s["case"]["motion"].get("tracer", False)
    st = 0.0 if tracer else s["stokes"]["relaxation_time_s"] / tau_eta
    R = k["contact_distance_m"]
    st_gamma = k["saffman_turner_gamma_m3_s"]
    kin = k["kinematic_gamma_m3_s"]
    kin_ci = k["kinematic_gamma_m3_s_ci95"]
    kc = kin / k["gamma_m3_s"]
    # kinematic/counted: its interval from the two intervals' relative half-widths in quadrature.
    rel = math.hypot((kin_ci[1] - kin_ci[0]) / (2 * kin),
                     (k["gamma_m3_s_ci95"][1] - k["gamma_m3_s_ci95"][0]) / (2 * k["gamma_m3_s"]))
    wr = k["mean_abs_radial_velocity_m_s"]
    wr_ci = k["mean_abs_radial_velocity_m_s_ci95"]
    u = R / tau_eta
    re = f"{dns['re_lambda']:.1f}" if dns else "-"
    print(f"| {name} | {st:.3f} | {R / eta:.3f} | {re} | {k['contacts']} "
          f"| {pm(k['gamma_m3_s'], k['gamma_m3_s_ci95'], st_gamma)} | {pm(kin, kin_ci, st_gamma)} "
          f"| {pm(k['gamma_m3_s'], k.get('gamma_m3_s_batch_ci95'), st_gamma)} "
          f"| {kc:.3f} +- {kc * rel:.3f} | {pm(k['g_contact'], k['g_contact_ci95'])} | {pm(wr, wr_ci, u)} "
          f"| {s['run']['wall_time_s']:.0f} |")
    rows.append({"run": name, "grid": dns["grid"] if dns else None, "st": st, "r_over_eta": R / eta, "re_lambda": dns["re_lambda"] if dns else None,
                 "contacts": k["contacts"], "gamma_over_st": k["gamma_m3_s"] / st_gamma,
                 "gamma_over_st_ci95": [v / st_gamma for v in k["gamma_m3_s_ci95"]],
                 "gamma_over_st_batch_ci95": [v / st_gamma for v in k["gamma_m3_s_batch_ci95"]]
                 if k.get("gamma_m3_s_batch_ci95") else None,
                 "kinematic_over_st": kin / st_gamma, "kinematic_over_st_ci95": [v / st_gamma for v in kin_ci],
                 "g": k["g_contact"], "g_ci95": k["g_contact_ci95"], "wr_over_r_tau": wr / u,
                 "wr_ci95": [v / u for v in wr_ci]})
json.dump(rows, open(os.path.join(d, f"kernel-{grid}.json"), "w"), indent=1)
print()
print(f"Saffman-Turner <abs(w_r)> for a Gaussian gradient: (2/pi)^1/2 (1/15)^1/2 R/tau_eta = "
      f"{math.sqrt(2 / math.pi) / math.sqrt(15):.4f} R/tau_eta.")
