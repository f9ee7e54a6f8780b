"""Is the counted contact rate of a kernel.sh run steady over its window?
From each run's timeseries.csv (contacts per output interval, 0.05 s in
kernel.sh) and summary.json: the contacts' correlation time, the 20 time
batches of the kernel block's counted interval (docs/dns.md section 8)
rebuilt from the timeseries (exact where window/20 is a whole number of
output intervals, else an interval astride two batches shared by overlap) with the merge the block's rule makes (10, 5 or 4 batches
while the lag-1 autocorrelation exceeds 2/sqrt(batches)), and the window's
first and second halves, each with a 95 % t-interval of its own 10 batches.
Rates as Gamma/Gamma_ST (the block's Saffman-Turner). Usage: python3
steady.py DIR (a kernel.sh work directory, e.g. $DNS_WORK/kernel-32-g-w0.55-15.55)"""
import csv, json, math, os, sys

T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262,
       10: 2.228, 11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131, 16: 2.120, 17: 2.110,
       18: 2.101, 19: 2.093}


def mean(x):
    return sum(x) / len(x)


def lag_one(x):
    m = mean(x)
    var = sum((v - m) ** 2 for v in x)
    return sum((a - m) * (b - m) for a, b in zip(x, x[1:])) / var if var > 0 else 0.0


def half_width(x):
    m = mean(x)
    sd = math.sqrt(sum((v - m) ** 2 for v in x) / (len(x) - 1))
    return T95[len(x) - 1] * sd / math.sqrt(len(x))


def batches(x, n):
    """Means of n equal time batches of the series x (one value an output
    interval), an interval that straddles two batches shared in proportion
    to its overlap (as if its contacts were spread evenly over it)."""
    out = [0.0] * n
    for j, v in enumerate(x):
        a, b = j * n / len(x), (j + 1) * n / len(x)  # the interval in batch units
        for i in range(int(a), min(n, math.ceil(b))):
            out[i] += v * (min(b, i + 1) - max(a, i)) / (b - a)
    return [o * n / len(x) for o in out]


def merged(b):
    """The block's rule: 20 batches merged by 2, 4, 5 while lag-1 > 2/sqrt(batches)."""
    steps = []
    for m in (1, 2, 4, 5):
        mb = [mean(b[i:i + m]) for i in range(0, len(b) - len(b) % m, m)]
        r = lag_one(mb)
        steps.append((len(mb), r))
        if r < 2 / math.sqrt(len(mb)):
            return mb, steps
    return mb, steps


def correlation_time(x, dt):
    """Integrated autocorrelation time, dt (1/2 + sum of rho_k up to the first rho_k <= 0)."""
    m = mean(x)
    var = sum((v - m) ** 2 for v in x) / len(x)
    s = 0.5
    for k in range(1, len(x) // 2):
        rho = sum((x[i] - m) * (x[i + k] - m) for i in range(len(x) - k)) / (len(x) * var)
        if rho <= 0:
            break
        s += rho
    return 2 * s * dt


d = sys.argv[1]
print("| run | window s | contacts (block; timeseries) | per 0.05 s: mean, sd/mean (Poisson) | min-max | "
      "correlation time s | lag-1 at 20, 10, 5, 4 batches -> batches used | counted +- (rebuilt batches) | "
      "first half | second half | second - first [95 %] |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
names = sorted(n for n in os.listdir(d) if os.path.isfile(os.path.join(d, n, "summary.json")))
names.sort(key=lambda n: 0.0 if n.endswith("tracer") else float(n.split("-st")[-1]))
for name in names:
    s = json.load(open(os.path.join(d, name, "summary.json")))
    k = s["kernel"]
    t0, w = k["start_time_s"], k["window_s"]
    rows = list(csv.DictReader(open(os.path.join(d, name, "timeseries.csv"))))
    dt = float(rows[1]["time_s"]) - float(rows[0]["time_s"])
    c = [int(r["collisions_interval"]) for r in rows if float(r["time_s"]) > t0 + 1e-9]
    scale = k["gamma_over_saffman_turner"] / mean(c)  # Gamma/Gamma_ST per mean contacts a interval
    b20 = batches(c, 20)
    used, steps = merged(b20)
    lag = ", ".join(f"{r:.2f}" for _, r in steps)
    hw = half_width(used) * scale
    h1, h2 = c[:len(c) // 2], c[len(c) // 2:]
    m1, m2 = mean(h1) * scale, mean(h2) * scale
    e1, e2 = half_width(batches(h1, 10)) * scale, half_width(batches(h2, 10)) * scale
    dd, de = m2 - m1, math.hypot(e1, e2)
    print(f"| {name} | {t0:g}-{t0 + w:g} | {k['contacts']}; {sum(c)} | {mean(c):.1f}, {math.sqrt(sum((v - mean(c)) ** 2 for v in c) / (len(c) - 1)) / mean(c):.3f} "
          f"({1 / math.sqrt(mean(c)):.3f}) | {min(c)}-{max(c)} | {correlation_time(c, dt):.3f} | {lag} -> {len(used)} "
          f"| {k['gamma_over_saffman_turner']:.3f} +- {hw:.3f} ({100 * hw / k['gamma_over_saffman_turner']:.1f} %) "
          f"| {m1:.3f} +- {e1:.3f} | {m2:.3f} +- {e2:.3f} | {dd:+.3f} [{dd - de:+.3f}, {dd + de:+.3f}] |")
