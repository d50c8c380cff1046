#!/usr/bin/env bash
# initial.layout moved from the hybrid into dem (one implementation): scenes
# that existed before must give byte-identical results (outside cost and
# timings) and artifacts, old binary against new in one invocation. The dem
# and hybrid examples (shrunk by examples_compare.py) and variants: the
# hybrid's three layouts, pour fills, a polygon, counts, ccw. Then `validate`
# messages of refused layouts (hybrid) must match too.
# Usage: tests/bench/hybrid/ident_same.sh [OLD_TUMBLER] (default /work/benchbin/tumbler)
set -euo pipefail
cd "$(dirname "$0")/../../.."
OLD=${1:-/work/benchbin/tumbler}
NEW=${NEW:-build/tumbler}
T=$(mktemp -d /tmp/ident-same.XXXXXX)
trap 'rm -rf "$T"' EXIT
echo "load: $(uptime)"
python3 - "$T" <<'PY'
import json, sys, copy
t = sys.argv[1]
ex = "schema/examples/"
base = json.load(open(ex + "hybrid-identical-side-by-side.json"))
def put(name, sc): json.dump(sc, open(f"{t}/{name}.json", "w"))
for lay in ("side_by_side", "layered", "mixed"):
    s = copy.deepcopy(base); s["initial"] = {"layout": lay}
    s["container"]["radius"] = 0.015; s["rotation"]["revolutions"] = 0.3
    put("hybrid-" + lay, s)
s = copy.deepcopy(base); del s["initial"]; s["container"]["radius"] = 0.015
s["rotation"] = {"rpm": 2, "revolutions": 0.3, "direction": "ccw"}; put("hybrid-nolayout-ccw", s)
s = copy.deepcopy(base); s["fill"]["method"] = "pour"; s["container"]["radius"] = 0.015
s["rotation"]["revolutions"] = 0.3; s["seed"] = 7; put("hybrid-side-pour-seed7", s)
s = copy.deepcopy(base); s["initial"] = {"layout": "layered"}
s["container"] = {"shape": "regular_polygon", "sides": 6, "radius": 0.015, "length": 0.006}
s["rotation"]["revolutions"] = 0.3; s["outputs"] = ["lacey", "segregation", "repose_angle"]; put("hybrid-layered-hexagon", s)
d = copy.deepcopy(base); d["engine"] = "dem"; del d["initial"]; del d["material"]
d["container"]["radius"] = 0.012; d["rotation"] = {"rpm": 5, "revolutions": 0.02}; put("dem-identical-mixed", d)
d2 = copy.deepcopy(d); d2["fill"]["method"] = "pour"; d2["seed"] = 3; put("dem-identical-pour", d2)
d3 = copy.deepcopy(d); del d3["fill"]
for k, sp in enumerate(d3["species"]): del sp["mass_fraction"]; sp["count"] = 120 + 30 * k
put("dem-identical-counts", d3)
PY
python3 tests/bench/layering/examples_compare.py "$NEW" "$OLD" \
  schema/examples/dem-*.json schema/examples/hybrid-*.json schema/examples/geometric-*.json "$T"/*.json
# examples_compare settles every scene for 0.05 s only, which the bidisperse
# hybrid example does not survive (both builds fail alike): that one again,
# small but settled as written
python3 - "$NEW" "$OLD" <<'PY'
import json, subprocess, sys
new, old = sys.argv[1], sys.argv[2]
def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k != "cost" and "seconds" not in k and "wall" not in k and "cpu" not in k}
    if isinstance(x, list): return [strip(v) for v in x]
    return x
s = json.load(open("schema/examples/hybrid-segregation-slab.json"))
s["container"]["radius"] = 0.015; s["rotation"]["revolutions"] = 0.2; s["material"] = {"dynamic_angle": 30, "static_angle": 25}
outs = [json.dumps(strip(json.loads(subprocess.run(["nice", "-n", "10", b, "run", "-"], input=json.dumps(s), capture_output=True, text=True).stdout)), sort_keys=True) for b in (new, old)]
print(("SAME" if outs[0] == outs[1] else "DIFF"), "hybrid-segregation-slab R 15 mm, 0.2 rev, angles 30/25, as settled:", outs[0][:160])
PY
# validate: refused layouts, same pointers and messages
python3 - "$NEW" "$OLD" <<'PY'
import json, subprocess, sys, copy
new, old = sys.argv[1], sys.argv[2]
base = json.load(open("schema/examples/hybrid-identical-side-by-side.json"))
bad = []
s = copy.deepcopy(base); s["species"][1]["friction"] = 0.3; bad.append(s)
s = copy.deepcopy(base); s["species"] = s["species"][:1]; s["species"][0]["mass_fraction"] = 1; bad.append(s)
s = copy.deepcopy(base); s["initial"] = {"layout": "diagonal"}; bad.append(s)
s = copy.deepcopy(base); s["initial"] = {"layout": 3}; bad.append(s)
s = copy.deepcopy(base); s["initial"] = {"layout": "side_by_side", "extra": 1}; bad.append(s)
ok = True
for i, sc in enumerate(bad):
    outs = []
    for b in (new, old):
        p = subprocess.run([b, "run", "-"], input=json.dumps(sc), capture_output=True, text=True)
        outs.append((p.returncode, p.stdout, p.stderr))
    # the same status, pointers and messages; the order of several errors
    # may differ (the layout check moved into dem's reader, before outputs)
    errs = [sorted((e["pointer"], e["detail"]) for e in json.loads(o[2])["errors"]) for o in outs]
    same = outs[0][0] == outs[1][0] != 0 and errs[0] == errs[1]; ok &= same
    print(("SAME" if same else "DIFF") + (" (order differs)" if same and outs[0] != outs[1] else ""),
          "refused layout", i, "rc", outs[0][0], json.loads(outs[0][2])["detail"][:160])
print("VALIDATE ALL SAME" if ok else "VALIDATE SOME DIFFER")
PY
echo "load: $(uptime)"
