"""Draws g(R) and Gamma/Gamma_ST against St = tau_p/tau_eta from the
kernel-N.json tables kernel.py writes (one series per grid, correlated
apart), as an SVG with 95 % error bars. No plotting library needed.
Usage: python3 kernel_figure.py OUT.svg kernel-32.json [kernel-48.json ...]"""
import json, math, sys

out, files = sys.argv[1], sys.argv[2:]
series = []
colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b"]
for k, f in enumerate(files):
    rows = json.load(open(f))
    dns = [r for r in rows if r["run"].startswith("dns")]
    cor = [r for r in rows if r["run"].startswith("cor")]
    if dns:
        r0 = dns[0]
        name = f"dns {r0['grid']}^3, Re_lambda {r0['re_lambda']:.0f}, R/eta {r0['r_over_eta']:.2f}"
        series.append((name, colours[k % len(colours)], "o", dns))
    if cor:
        series.append((f"correlated, 3 eta box, R/eta {cor[0]['r_over_eta']:.2f}", "#ff7f0e", "s", cor))

W, H = 900, 440
panels = [("g", "g_ci95", "g(R) at contact", False),
          ("gamma_over_st", "gamma_over_st_ci95", "Gamma / Gamma_ST (counted; log)", True)]
pw, ph, left, top = 330, 260, 80, 40
# St axis: tracers (St = 0) drawn at 0.05 on a log axis.
x_lo, x_hi = 0.03, 3.0
ST0 = 0.05


def xmap(st, x0):
    s = max(st, ST0) if st > 0 else ST0
    return x0 + pw * (math.log10(s) - math.log10(x_lo)) / (math.log10(x_hi) - math.log10(x_lo))


svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="DejaVu Sans, sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>']
for p, (key, ci, label, log_y) in enumerate(panels):
    x0 = left + p * (pw + 110)
    vals = [v for _, _, _, rows in series for r in rows for v in r[ci]]
    if log_y:
        y_lo, y_hi = 0.5, 10 ** math.ceil(math.log10(max(vals) * 1.2))
        ticks = [t for t in [0.5, 1, 2, 5, 10, 20, 50, 100, 200] if t <= y_hi]

        def ymap(v):
            return top + ph - ph * (math.log10(v) - math.log10(y_lo)) / (math.log10(y_hi) - math.log10(y_lo))
    else:
        y_lo, y_hi = 0.0, max(2.0, math.ceil(max(vals) * 1.1))
        step = 0.5 if y_hi <= 4 else 1.0 if y_hi <= 8 else 2.0
        ticks = [k * step for k in range(int(y_hi / step) + 1)]

        def ymap(v):
            return top + ph - ph * (v - y_lo) / (y_hi - y_lo)

    svg.append(f'<rect x="{x0}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="black"/>')
    for t in [0.1, 0.2, 0.5, 1, 2]:
        x = xmap(t, x0)
        svg.append(f'<line x1="{x:.1f}" y1="{top + ph}" x2="{x:.1f}" y2="{top + ph + 5}" stroke="black"/>')
        svg.append(f'<text x="{x:.1f}" y="{top + ph + 18}" text-anchor="middle">{t:g}</text>')
    x = xmap(ST0, x0)
    svg.append(f'<text x="{x:.1f}" y="{top + ph + 18}" text-anchor="middle">0</text>')
    svg.append(f'<text x="{x0 + pw / 2}" y="{top + ph + 36}" text-anchor="middle">St = tau_p / tau_eta (log; tracers at left)</text>')
    for v in ticks:
        y = ymap(v)
        svg.append(f'<line x1="{x0 - 5}" y1="{y:.1f}" x2="{x0}" y2="{y:.1f}" stroke="black"/>')
        svg.append(f'<text x="{x0 - 8}" y="{y + 4:.1f}" text-anchor="end">{v:g}</text>')
    y1 = ymap(1.0)
    svg.append(f'<line x1="{x0}" y1="{y1:.1f}" x2="{x0 + pw}" y2="{y1:.1f}" stroke="#999" stroke-dasharray="4 3"/>')
    svg.append(f'<text x="{x0 + pw / 2}" y="{top - 12}" text-anchor="middle" font-weight="bold">{label}</text>')
    for s, (name, colour, marker, rows) in enumerate(series):
        dx = (s - (len(series) - 1) / 2) * 5
        pts = []
        for r in sorted(rows, key=lambda r: r["st"]):
            x = xmap(r["st"], x0) + dx
            y = ymap(r[key])
            # The counted kernel's batch-means interval where the run has it.
            c = r.get(ci.replace("_ci95", "_batch_ci95")) or r[ci]
            lo, hi = ymap(c[0]), ymap(c[1])
            pts.append((x, y))
            svg.append(f'<line x1="{x:.1f}" y1="{lo:.1f}" x2="{x:.1f}" y2="{hi:.1f}" stroke="{colour}"/>')
            for yy in (lo, hi):
                svg.append(f'<line x1="{x - 3:.1f}" y1="{yy:.1f}" x2="{x + 3:.1f}" y2="{yy:.1f}" stroke="{colour}"/>')
            if marker == "o":
                svg.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="4" fill="{colour}"/>')
            else:
                svg.append(f'<rect x="{x - 4:.1f}" y="{y - 4:.1f}" width="8" height="8" fill="{colour}"/>')
        if marker == "o" and len(pts) > 1:
            d = " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)
            svg.append(f'<polyline points="{d}" fill="none" stroke="{colour}" stroke-width="1"/>')
# Legend: two entries a row under the panels.
legend_y = top + ph + 62
for s_, (name, colour, marker, _) in enumerate(series):
    x = left + (s_ % 2) * 430
    y = legend_y + 20 * (s_ // 2)
    if marker == "o":
        svg.append(f'<circle cx="{x}" cy="{y}" r="4" fill="{colour}"/>')
    else:
        svg.append(f'<rect x="{x - 4}" y="{y - 4}" width="8" height="8" fill="{colour}"/>')
    svg.append(f'<text x="{x + 10}" y="{y + 4}">{name}</text>')
svg.append(f'<text x="{left}" y="{legend_y + 20 * ((len(series) + 1) // 2) + 8}" font-size="11">'
           'Ghost particles of one size, gravity off, baseline gas; error bars: 95 % intervals (batch means; '
           'counted kernel: exact Poisson where no batch-means interval was measured).</text>')
svg.append("</svg>")
open(out, "w").write("\n".join(svg) + "\n")
