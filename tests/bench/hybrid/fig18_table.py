#!/usr/bin/env python3
"""Figure 18 table (tests/bench/hybrid/fig18.sh): full dem against hybrid per
fill, mean and standard deviation over seeds of the segregation and Lacey
indices, at the run's end and averaged over its last fifth (the indices swing
with each avalanche, so the tail mean is the steadier "final value"), and the
hybrid's difference from full dem, relative to full dem's mean and against full
dem's seed spread (the issue's criteria: within the spread and within 10 %).
Usage: fig18_table.py OUTDIR FILL..."""
import glob, json, statistics as st, sys

def tail_mean(series, frac=0.2):
    pts = series["points"]
    x1 = pts[-1][0]
    tail = [y for x, y in pts if x >= (1 - frac) * x1 - 1e-12]
    return sum(tail) / len(tail)

def sd(v):
    return st.stdev(v) if len(v) > 1 else float("nan")

out, fills = sys.argv[1], sys.argv[2:]
print("fill engine  seeds particles  seg_end mean sd  seg_tail mean sd  lacey_end mean sd  lacey_tail mean sd  rotation CPU s (mean)  rotation work")
rows = {}
for f in fills:
    for eng in ("dem", "hybrid"):
        rs = []
        for p in sorted(glob.glob("%s/%s-f%s-s*.out" % (out, eng, f))):
            try:
                rs.append(json.load(open(p)))
            except ValueError:
                pass  # running or failed
        if not rs:
            continue
        seg_e = [r["summary"]["segregation_final"] for r in rs]
        lac_e = [r["summary"]["lacey_final"] for r in rs]
        seg_t = [tail_mean(r["series"]["segregation"]) for r in rs]
        lac_t = [tail_mean(r["series"]["lacey"]) for r in rs]
        c = [r["cost"] for r in rs]
        work = [x.get("rotation_particle_steps", x.get("rotation_steps", 0) * x["particles"]) for x in c]
        cpu = [x.get("rotation_cpu_seconds", float("nan")) for x in c]
        rows[(f, eng)] = dict(seg_e=seg_e, lac_e=lac_e, seg_t=seg_t, lac_t=lac_t)
        print("%4s %-6s %2d %6d   %.3f %.3f   %.3f %.3f   %.3f %.3f   %.3f %.3f   %.0f   %.3g" % (
            f, eng, len(rs), c[0]["particles"], st.mean(seg_e), sd(seg_e), st.mean(seg_t), sd(seg_t),
            st.mean(lac_e), sd(lac_e), st.mean(lac_t), sd(lac_t), st.mean(cpu), st.mean(work)))
print()
print("fill quantity     dem mean  dem sd  hybrid mean  hybrid - dem  relative  within dem sd  within 10 %")
for f in fills:
    d, h = rows.get((f, "dem")), rows.get((f, "hybrid"))
    if not d or not h:
        continue
    for key, name in (("seg_e", "seg end"), ("seg_t", "seg tail"), ("lac_e", "lacey end"), ("lac_t", "lacey tail")):
        dm, ds, hm = st.mean(d[key]), sd(d[key]), st.mean(h[key])
        diff = hm - dm
        rel = diff / dm if dm else float("nan")
        print("%4s %-11s  %7.3f  %6.3f  %11.3f  %+11.3f  %+7.1f%%  %-13s  %s" % (
            f, name, dm, ds, hm, diff, 100 * rel, "yes" if abs(diff) <= ds else "no",
            "yes" if abs(rel) <= 0.10 else "no"))
