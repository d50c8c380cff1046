# The same HTTP requests (POST, idempotent replays, every GET /jobs filter,
# sort, cursor and refusal, GET /jobs/{id}, ?parent=, DELETE) against two
# daemons (new and old binary, fresh databases); bodies compared with ids and
# times normalised. Usage: python3 api_compare.py NEW_TUMBLER OLD_TUMBLER
# Same requests against two daemons (old and new binary); responses compared
# with ids and times replaced by placeholders.
import json, subprocess, sys, time, http.client, re, os, tempfile, socket
def free_port():
    s = socket.socket(); s.bind(("127.0.0.1", 0)); p = s.getsockname()[1]; s.close(); return p
def start(binary):
    d = tempfile.mkdtemp(prefix="lay-api-")
    port = free_port()
    p = subprocess.Popen([binary, "serve", "--listen", f"127.0.0.1:{port}", "--db", f"{d}/t.db", "--workers", "1"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    for _ in range(100):
        try:
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=5); c.request("GET", "/health"); c.getresponse().read(); break
        except Exception: time.sleep(0.1)
    return p, port
def req(port, method, path, body=None, headers=None):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    h = {"Content-Type": "application/json"} if body is not None else {}
    h.update(headers or {})
    c.request(method, path, body=json.dumps(body) if body is not None else None, headers=h)
    r = c.getresponse(); t = r.read().decode()
    return r.status, t
scenes = [
  {"engine": "geometric", "label": "a", "container": {"shape": "regular_polygon", "sides": 3, "radius": 0.1}, "outputs": ["efficiency"], "fill": {"level": 0.4}, "rotation": {"revolutions": 1}, "resolution": {"cells": 48}, "seed": 1},
  {"engine": "geometric", "label": "b", "container": {"shape": "regular_polygon", "sides": 4, "radius": 0.1}, "outputs": ["efficiency"], "fill": {"level": 0.5}, "rotation": {"revolutions": 1}, "resolution": {"cells": 48}, "seed": 2},
  {"engine": "geometric", "container": {"shape": "circle", "radius": 0.1}, "outputs": ["efficiency"], "fill": {"level": 0.3}, "rotation": {"revolutions": 1}, "resolution": {"cells": 48},
   "sweep": {"parameter": "fill.level", "from": 0.3, "to": 0.5, "step": 0.2, "metric": "efficiency"}},
  {"study": "sweep", "scene": {"engine": "geometric", "container": {"shape": "circle", "radius": 0.1}, "outputs": ["efficiency"], "rotation": {"revolutions": 1}, "resolution": {"cells": 48}, "fill": {"level": 0.3}}, "parameter": "fill.level", "values": [0.3, 0.5], "metric": "efficiency"},
  {"engine": "geometric", "label": "bad", "fill": {"level": 7}},
]
def run(binary):
    p, port = start(binary)
    out = []
    ids = []
    try:
        for sc in scenes:
            st, t = req(port, "POST", "/jobs", sc); out.append(("POST", st, t))
            try: ids.append(json.loads(t).get("id"))
            except Exception: pass
        st, t = req(port, "POST", "/jobs", scenes[0], {"Idempotency-Key": "k1"}); out.append(("POSTidem", st, t))
        st, t = req(port, "POST", "/jobs", scenes[0], {"Idempotency-Key": "k1"}); out.append(("POSTidem2", st, t))
        ids = [i for i in ids if i]
        for _ in range(300):
            st, t = req(port, "GET", "/jobs?state=accepted,running")
            if json.loads(t)["count"] == 0: break
            time.sleep(0.2)
        for path in ["/jobs", "/jobs?limit=2", "/jobs?sort=-efficiency", "/jobs?parent=none", "/jobs?kind=sweep",
                     "/jobs?engine=geometric&fill_min=0.35", "/jobs?shape=triangle", "/jobs?label=", "/jobs?label=a&state=successful", "/jobs?created_after=2020-01-01T00:00:00Z", "/jobs?created_before=nope", "/jobs?limit=1001", "/jobs?fill_min=x", "/jobs?engine=", "/jobs?parent=zzz", "/jobs?sort=fill&limit=1", "/jobs?nosuchmetric_min=1", "/jobs?bogus=1", "/jobs?limit=0", "/jobs?sort=nosuch",
                     "/jobs?state=weird", "/jobs?efficiency_min=0.1&sort=fill"] + \
                    [f"/jobs/{i}" for i in ids] + [f"/jobs?parent={i}" for i in ids]:
            st, t = req(port, "GET", path); out.append((path, st, t))
            if path == "/jobs?limit=2":
                n = json.loads(t).get("next")
                if n: st, t = req(port, "GET", n); out.append(("next", st, t))
        st, t = req(port, "DELETE", f"/jobs/{ids[0]}"); out.append(("DELETE", st, t))
        st, t = req(port, "GET", f"/jobs/{ids[0]}"); out.append(("after delete", st, t))
    finally:
        p.terminate(); p.wait()
    return out, ids
def norm(t, ids):
    for k, i in enumerate(ids): t = t.replace(i, f"<id{k}>")
    t = re.sub(r'\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d+Z', '<time>', t)
    t = re.sub(r'[0-9a-f]{16}', '<hex>', t)
    t = re.sub(r'cursor=[0-9a-f]+', 'cursor=<c>', t)
    t = re.sub(r'"(wall_seconds|cpu_seconds|[a-z_]*seconds[a-z_]*|rate|[a-z_]*per_s[a-z_]*)":\s*[0-9.e+-]+', r'"\1":<t>', t)
    return t
a, ia = run(sys.argv[1]); b, ib = run(sys.argv[2])
same = 0
for (pa, sa, ta), (pb, sb, tb) in zip(a, b):
    x, y = norm(ta, ia), norm(tb, ib)
    ok = norm(pa, ia) == norm(pb, ib) and sa == sb and x == y
    same += ok
    print("SAME" if ok else "DIFF", pa, sa, len(ta))
    if not ok: print("  new:", x[:600]); print("  old:", y[:600])
print(f"{same}/{len(a)} identical, {len(a)} vs {len(b)} requests")
