# Byte-identical results of two builds: each schema/examples scene, shrunk
# (cells <= 96, particles <= 1500, 0.5 revolutions), run by both binaries'
# `tumbler run`; the result without cost/timings and the artifacts' hashes
# are compared. Usage: python3 examples_compare.py NEW_TUMBLER OLD_TUMBLER SCENE.json...
import json, subprocess, sys, os, glob, hashlib
new, old = sys.argv[1], sys.argv[2]
files = sys.argv[3:]
def cap(d, path, v):
    o = d
    for k in path[:-1]:
        if not isinstance(o, dict) or k not in o: return
        o = o[k]
    if isinstance(o, dict) and isinstance(o.get(path[-1]), (int, float)) and o[path[-1]] > v:
        o[path[-1]] = v
def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k not in ("cost",) and "seconds" not in k and "wall" not in k and "cpu" not in k}
    if isinstance(x, list): return [strip(v) for v in x]
    return x
ok = True
for f in files:
    sc = json.load(open(f))
    cap(sc, ["resolution","cells"], 96); cap(sc, ["resolution","particles"], 1500)
    cap(sc, ["rotation","revolutions"], 0.5); cap(sc, ["fill","level"], 0.2)
    for s in sc.get("species", []) if isinstance(sc.get("species"), list) else []:
        if isinstance(s, dict) and isinstance(s.get("count"), int) and s["count"] > 100: s["count"] = 100
    if "dem" in sc or sc.get("engine") in ("dem","hybrid"):
        sc.setdefault("dem", {}).setdefault("settle", {})["max_time"] = 0.05
    if sc.get("engine") == "hybrid" and "material" not in sc:
        sc["material"] = {"dynamic_angle": 30, "static_angle": 25}
    if "sweep" in sc and isinstance(sc["sweep"].get("values"), list): sc["sweep"]["values"] = sc["sweep"]["values"][:2]
    r = sc.get("rotation", {}).get("revolutions")
    if isinstance(sc.get("snapshots"), dict) and isinstance(sc["snapshots"].get("revolutions"), list) and r:
        sc["snapshots"]["revolutions"] = sorted(set(min(x, r) for x in sc["snapshots"]["revolutions"]))
    txt = json.dumps(sc)
    outs = []
    for b in (new, old):
        d = f"/tmp/layering-cmp/art-{os.path.basename(b)}-{os.getpid()}"
        os.makedirs(d, exist_ok=True)
        p = subprocess.run(["nice","-n","10",b,"run","-","--artifacts",d], input=txt, capture_output=True, text=True, timeout=600)
        arts = sorted((n, hashlib.sha1(open(os.path.join(d,n),'rb').read()).hexdigest()) for n in os.listdir(d))
        for n in os.listdir(d): os.remove(os.path.join(d,n))
        try: doc = strip(json.loads(p.stdout))
        except Exception: doc = ("rc", p.returncode, p.stdout[:200], p.stderr[:200])
        outs.append((json.dumps(doc, sort_keys=True), arts))
    same = outs[0] == outs[1]
    ok &= same
    print(("SAME " if same else "DIFF ") + os.path.basename(f), len(outs[0][0]), "bytes,", len(outs[0][1]), "artifacts", outs[0][0][:160] if len(outs[0][0]) < 400 else "", flush=True)
print("ALL SAME" if ok else "SOME DIFFER")
