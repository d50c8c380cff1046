# Instructions per GET /jobs/{id} of a daemon under callgrind (one finished
# job, counters zeroed, N keep-alive GETs, whole process counted): a
# load-independent figure for comparing two builds.
# Usage: python3 callgrind_get.py TUMBLER TAG N
import subprocess, sys, time, json, http.client, tempfile, os, re, glob
binary, tag = sys.argv[1], sys.argv[2]
d = tempfile.mkdtemp(prefix="lay-cg-")
port = 19600 + (hash(tag) % 300)
p = subprocess.Popen(["valgrind", "--tool=callgrind", f"--callgrind-out-file={d}/cg.out", binary, "serve",
                      "--listen", f"127.0.0.1:{port}", "--db", f"{d}/t.db", "--workers", "1",
                      "--isolation", "thread", "--http-threads", "1", "--integrity-timeout", "0"],
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
def conn():
    for _ in range(600):
        try:
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=60); c.request("GET", "/health"); c.getresponse().read(); return c
        except Exception: time.sleep(0.2)
c = conn()
c.request("POST", "/jobs", body=json.dumps({"engine":"geometric","container":{"shape":"circle","radius":0.1},"rotation":{"revolutions":1},"resolution":{"cells":48},"outputs":["efficiency"]}), headers={"Content-Type":"application/json"})
jid = json.loads(c.getresponse().read())["id"]
for _ in range(600):
    c.request("GET", f"/jobs/{jid}"); s = json.loads(c.getresponse().read())["status"]
    if s == "successful": break
    time.sleep(0.2)
N = int(sys.argv[3])
def counters():
    out = subprocess.run(["callgrind_control", "-s", str(p.pid)], capture_output=True, text=True).stdout
    m = re.search(r"Events collected: .*?\n\s*Ir[^\n]*\n\s*([\d,]+)", out) or re.search(r"Ir\D*([\d,]+)", out)
    return out
subprocess.run(["callgrind_control", "-z", str(p.pid)], capture_output=True)
for _ in range(N):
    c.request("GET", f"/jobs/{jid}"); c.getresponse().read()
subprocess.run(["callgrind_control", "-d", str(p.pid)], capture_output=True)
time.sleep(1)
p.terminate(); p.wait()
files = sorted(glob.glob(f"{d}/cg.out*"), key=os.path.getmtime)
tot = None
for f in files:
    for line in open(f):
        if line.startswith("summary:") or line.startswith("totals:"):
            v = int(line.split()[1])
            if "cg.out." in f and tot is None: tot = v
    # the dump after zeroing is the numbered file
for f in files:
    if re.search(r"cg\.out\.\d+$", f):
        for line in open(f):
            if line.startswith("summary:"): tot = int(line.split()[1])
print(tag, "instructions per GET:", tot / N if tot else None, "files", [os.path.basename(f) for f in files])
