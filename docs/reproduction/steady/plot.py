#!/usr/bin/env python3
"""The first steady-state drum comparison (issue 15): summary.csv, theta_t.csv and
theta_t.svg from the runs' `granulard run ... --db` outputs in a directory.

usage: plot.py RUN_DIR OUT_DIR   (RUN_DIR holds NAME.json, NAME.out, NAME.db per run)
"""
import glob, json, math, os, sqlite3, sys

run_dir, out_dir = sys.argv[1], sys.argv[2]
FIELDS = ["steady_state", "transient_time", "revolutions_measured", "theta_mean_deg", "theta_sem_deg",
          "theta_sd_deg", "theta_autocorrelation_time", "slip_events", "slip_size_mean_deg", "slip_size_max_deg",
          "slips_per_revolution", "v_bar_mean", "v_bar_sem", "creep_number", "creep_number_label_only",
          "rotation_start", "sim_time", "max_overlap", "wall_seconds", "dt"]
runs = []
for out in sorted(glob.glob(os.path.join(run_dir, "*.out"))):
    name = os.path.basename(out)[:-4]
    res = json.load(open(out))
    req = json.load(open(os.path.join(run_dir, name + ".json")))
    db = sqlite3.connect(os.path.join(run_dir, name + ".db"))
    pts = db.execute("select t, value from samples_v where name = 'theta' order by t").fetchall()
    runs.append((name, req, res, pts))

with open(os.path.join(out_dir, "summary.csv"), "w") as f:
    f.write("run,model,seed,omega,status," + ",".join(FIELDS) + "\n")
    for name, req, res, _ in runs:
        s = res.get("summary", {})
        f.write(f"{name},{req['grains']['model']},{req['seed']},{req['drum']['omega']},{res['status']}," +
                ",".join(repr(s.get(k, float('nan'))) for k in FIELDS) + "\n")
with open(os.path.join(out_dir, "theta_t.csv"), "w") as f:
    f.write("run,t,theta_deg\n")
    for name, _, _, pts in runs:
        for t, v in pts:
            f.write(f"{name},{t!r},{v!r}\n")

# Theta against revolutions since the rotation started; the transient's end marked.
W, H, L, R, T, B = 860, 480, 70, 20, 40, 60
colors = {"composite": ["#1f4e9c", "#5b8ad6"], "sphere": ["#b3361b", "#e58a5e"]}
series = []
for name, req, res, pts in runs:
    s = res["summary"]
    om = req["drum"]["omega"]
    rev = 2 * math.pi / om
    t0 = s["rotation_start"]
    xs = [((t - t0) / rev, v) for t, v in pts if t >= t0]
    series.append((name, req, s, rev, xs))
xmax = max(p[0] for *_, xs in series for p in xs)
ys = [p[1] for *_, xs in series for p in xs]
ymin, ymax = math.floor(min(ys) / 5) * 5, math.ceil(max(ys) / 5) * 5 + 15  # room for the legend above the data
X = lambda x: L + (W - L - R) * x / xmax
Y = lambda y: T + (H - T - B) * (ymax - y) / (ymax - ymin)
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="13">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<text x="{W/2}" y="22" text-anchor="middle" font-size="15">Theta(t), quick drum (D = 80, 100 grains), Omega = 8 Omega_0 = {series[0][1]["drum"]["omega"]:.3g} 1/T; dashed: transient end</text>',
       f'<rect x="{L}" y="{T}" width="{W-L-R}" height="{H-T-B}" fill="none" stroke="black"/>']
k = 0.0
while k <= xmax + 1e-9:
    svg.append(f'<line x1="{X(k)}" y1="{H-B}" x2="{X(k)}" y2="{H-B+5}" stroke="black"/><text x="{X(k)}" y="{H-B+20}" text-anchor="middle">{k:g}</text>')
    k += 0.25
for y in range(int(ymin), int(ymax) + 1, 5):
    svg.append(f'<line x1="{L-5}" y1="{Y(y)}" x2="{L}" y2="{Y(y)}" stroke="black"/><text x="{L-8}" y="{Y(y)+4}" text-anchor="end">{y}</text>')
svg.append(f'<text x="{(L+W-R)/2}" y="{H-18}" text-anchor="middle">revolutions since the rotation started</text>')
svg.append(f'<text x="18" y="{(T+H-B)/2}" text-anchor="middle" transform="rotate(-90 18 {(T+H-B)/2})">Theta (deg)</text>')
svg_legend = [f'<rect x="{L+8}" y="{T+5}" width="430" height="{17*len(series)+8}" fill="white" stroke="#999"/>']
for i, (name, req, s, rev, xs) in enumerate(series):
    c = colors[req["grains"]["model"]][req["seed"] % 2]
    svg.append('<polyline fill="none" stroke-width="1" stroke="%s" points="%s"/>' % (c, " ".join(f"{X(x):.1f},{Y(y):.2f}" for x, y in xs)))
    if s["steady_state"] > 0:
        xt = s["transient_time"] / rev
        svg.append(f'<line x1="{X(xt)}" y1="{T}" x2="{X(xt)}" y2="{H-B}" stroke="{c}" stroke-dasharray="5,4" stroke-width="1.5"/>')
    ly = T + 18 + 17 * i
    label = (f'{req["grains"]["model"]} seed {req["seed"]}: {s["theta_mean_deg"]:.1f} +- {s["theta_sem_deg"]:.1f} deg, '
             f'{int(s["slip_events"])} slips, transient {s["transient_time"]:.1f} T' + ("" if s["steady_state"] > 0 else " (not steady)"))
    svg_legend.append(f'<line x1="{L+15}" y1="{ly-4}" x2="{L+40}" y2="{ly-4}" stroke="{c}" stroke-width="2"/><text x="{L+45}" y="{ly}">{label}</text>')
svg += svg_legend
svg.append("</svg>")
open(os.path.join(out_dir, "theta_t.svg"), "w").write("\n".join(svg))
