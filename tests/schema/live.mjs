// Contract check of schema/openapi.yaml against the REAL daemon: starts
// `tumbler serve` on a free loopback port with a temporary SQLite file, makes
// one request per documented route (successes and the documented errors), and
// checks that every answer's status code and media type are documented for
// that operation, that its body validates (Ajv, 2020-12) against the
// documented schema, and that documented headers (Location, Retry-After,
// WWW-Authenticate) are present.
// (The 413 probe is 16 kB over an 8 kB --max-body: small enough to sit in the
// socket buffer, so the early answer never races a reset of the upload.)
// Usage: node live.mjs TUMBLER_BIN [SCHEMA_DIR]
import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";
import * as yaml from "js-yaml";
import Ajv2020 from "ajv/dist/2020.js";
import addFormats from "ajv-formats";

const here = path.dirname(fileURLToPath(import.meta.url));
const bin = process.argv[2];
const schemaDir = path.resolve(process.argv[3] || path.join(here, "..", "..", "schema"));
let passed = 0;
let failed = 0;
function ok(cond, what, detail) {
  if (cond) passed++;
  else {
    failed++;
    console.log(`FAIL ${what}${detail ? `\n     ${detail}` : ""}`);
  }
  return cond;
}

if (!bin || !fs.existsSync(bin)) {
  console.log(`usage: node live.mjs TUMBLER_BIN [SCHEMA_DIR] (no binary at ${bin})`);
  process.exit(1);
}
const doc = yaml.load(fs.readFileSync(path.join(schemaDir, "openapi.yaml"), "utf8"));
const ajv = new Ajv2020({ strictSchema: true, strictRequired: false, strictTypes: false,
  strictTuples: false, allErrors: true, allowUnionTypes: true });
addFormats(ajv);
const fix = (s) => JSON.parse(JSON.stringify(s).replace(/"#\/components\/schemas\//g, '"urn:tumbler:openapi#/$defs/'));
ajv.addSchema({ $id: "urn:tumbler:openapi", $defs: fix(doc.components?.schemas || {}) });
const deref = (o) => (o && o.$ref ? deref(o.$ref.slice(2).split("/").reduce((a, k) => a?.[k], doc)) : o);

// The operation of `method path` in the document (templates match one segment).
function operation(method, urlPath) {
  const p = urlPath.split("?")[0];
  for (const [tmpl, item] of Object.entries(doc.paths || {})) {
    const re = new RegExp("^" + tmpl.replace(/\{[^}]+\}/g, "[^/]+") + "$");
    if (re.test(p)) return { tmpl, op: item[method.toLowerCase()] };
  }
  return { tmpl: null, op: null };
}

// ---- the daemon ----------------------------------------------------------------
const dir = fs.mkdtempSync(path.join(os.tmpdir(), "tumbler-live-"));
const token = "live-test-token";
fs.writeFileSync(path.join(dir, "tokens"), token + "\n");
const daemon = spawn(bin, ["serve", "--listen", "127.0.0.1:0", "--db", path.join(dir, "t.db"),
  "--workers", "1", "--max-queue", "1", "--max-body", "8192", "--token-file", path.join(dir, "tokens")],
{ cwd: dir, stdio: ["ignore", "pipe", "pipe"] });
let stderr = "";
daemon.stderr.on("data", (d) => { stderr += d; });
const base = await new Promise((resolve, reject) => {
  let out = "";
  const t = setTimeout(() => reject(new Error("no 'listening on' line within 20 s")), 20000);
  daemon.stdout.on("data", (d) => {
    out += d;
    const m = out.match(/listening on (http:\/\/127\.0\.0\.1:\d+)\n/);
    if (m) { clearTimeout(t); resolve(m[1]); }
  });
  daemon.on("exit", (c) => reject(new Error(`daemon exited ${c}: ${stderr}`)));
}).catch((e) => { ok(false, "daemon starts", e.message); return null; });

async function call(method, urlPath, { body, type = "application/json", headers = {}, auth = true } = {}) {
  const h = { ...headers };
  if (auth) h.Authorization = `Bearer ${token}`;
  if (body !== undefined) h["Content-Type"] = type;
  const r = await fetch(base + urlPath, { method, headers: h, body });
  const buf = Buffer.from(await r.arrayBuffer());
  return { status: r.status, headers: r.headers, buf, text: buf.toString("utf8") };
}

// Checks one answer against the document; returns the parsed JSON body if any.
function conforms(method, urlPath, r, wantStatus) {
  const what = `${method} ${urlPath} -> ${r.status}`;
  ok(r.status === wantStatus, `${method} ${urlPath}: status ${r.status}, want ${wantStatus}`, r.text.slice(0, 300));
  const { tmpl, op } = operation(method, urlPath);
  if (!ok(op, `${method} ${urlPath}: operation documented (${tmpl})`)) return;
  const resp = deref(op.responses?.[String(r.status)]);
  if (!ok(resp, `${what}: status documented for ${method.toUpperCase()} ${tmpl}`)) return;
  for (const [name] of Object.entries(resp.headers || {}))
    ok(r.headers.get(name) !== null, `${what}: documented header ${name} present`);
  const ct = (r.headers.get("content-type") || "").split(";")[0].trim();
  const media = resp.content?.[ct];
  if (!ok(media || !resp.content, `${what}: media type '${ct}' documented`, Object.keys(resp.content || {}).join(", "))) return;
  if (/json$/.test(ct)) {
    let body;
    try {
      body = JSON.parse(r.text);
    } catch (e) {
      ok(false, `${what}: body is JSON`, e.message);
      return;
    }
    if (media?.schema) {
      const v = ajv.compile(fix(media.schema));
      ok(v(body), `${what}: body matches the documented schema`,
        (v.errors || []).slice(0, 5).map((e) => `${e.instancePath || "/"} ${e.message}`).join("; "));
    }
    return body;
  }
}

const scene = JSON.stringify({ engine: "geometric", label: "live", container: { shape: "circle", radius: 0.1 },
  fill: { level: 0.3 }, material: { dynamic_angle: 60, static_angle: 52 },
  rotation: { direction: "cw", revolutions: 3 }, resolution: { cells: 48 },
  initial: { layout: "side_by_side" }, outputs: ["interface", "efficiency", "snapshots"], seed: 1 });
const longScene = JSON.stringify({ ...JSON.parse(scene), label: "live-long", rotation: { direction: "cw", revolutions: 2000 },
  resolution: { cells: 256 }, outputs: ["efficiency"] });

try {
  if (base) {
    for (const p of ["/", "/engines", "/engines/geometric", "/health", "/metrics", "/jobs"])
      conforms("GET", p, await call("GET", p), 200);
    conforms("GET", "/engines/no-such", await call("GET", "/engines/no-such"), 404);
    conforms("GET", "/jobs", await call("GET", "/jobs", { auth: false }), 401);
    conforms("GET", "/health", await call("GET", "/health", { auth: false }), 200);

    let r = await call("POST", "/jobs", { body: scene, headers: { "Idempotency-Key": "live-1" } });
    const info = conforms("POST", "/jobs", r, 201);
    const id = info?.jobID;
    conforms("POST", "/jobs", await call("POST", "/jobs", { body: scene, headers: { "Idempotency-Key": "live-1" } }), 200);
    // Same key, other body: 409 or 422 (the contract allows both).
    r = await call("POST", "/jobs", { body: scene.replace("live", "other"), headers: { "Idempotency-Key": "live-1" } });
    conforms("POST", "/jobs", r, r.status === 422 ? 422 : 409);
    // An invalid scene's 422 lists its fields.
    r = await call("POST", "/jobs", { body: JSON.stringify({ engine: "geometric", fill: { level: 7 } }) });
    ok(conforms("POST", "/jobs", r, 422)?.errors?.length >= 1, "invalid scene: 422 has errors[]");
    conforms("POST", "/jobs", await call("POST", "/jobs", { body: '{"engine":' }), 400);
    conforms("POST", "/jobs", await call("POST", "/jobs", { body: scene, type: "text/plain" }), 415);
    conforms("POST", "/jobs", await call("POST", "/jobs", { body: JSON.stringify({ engine: "geometric", label: "x".repeat(16384) }) }), 413);
    conforms("GET", "/jobs?limit=abc", await call("GET", "/jobs?limit=abc"), 400);
    conforms("GET", "/jobs/no-such-job", await call("GET", "/jobs/no-such-job"), 404);
    conforms("DELETE", "/jobs/no-such-job", await call("DELETE", "/jobs/no-such-job"), 404);

    if (ok(id, "a job id to follow")) {
      let status = "";
      for (let i = 0; i < 200 && !["successful", "failed", "dismissed"].includes(status); i++) {
        status = JSON.parse((await call("GET", `/jobs/${id}`)).text).status;
        if (status !== "successful") await new Promise((res) => setTimeout(res, 50));
      }
      ok(status === "successful", `job ${id} successful (got ${status})`);
      conforms("GET", `/jobs/${id}`, await call("GET", `/jobs/${id}`), 200);
      const res = conforms("GET", `/jobs/${id}/results`, await call("GET", `/jobs/${id}/results`), 200);
      conforms("GET", `/jobs/${id}/series/interface`, await call("GET", `/jobs/${id}/series/interface`), 200);
      conforms("GET", `/jobs/${id}/series/interface?format=csv`, await call("GET", `/jobs/${id}/series/interface?format=csv`), 200);
      conforms("GET", `/jobs/${id}/series/nope`, await call("GET", `/jobs/${id}/series/nope`), 404);
      const art = res?.artifacts?.[0]?.name;
      if (ok(art, "results list an artifact")) {
        conforms("GET", `/jobs/${id}/artifacts/${art}`, await call("GET", `/jobs/${id}/artifacts/${art}`), 200);
      }
      conforms("GET", `/jobs/${id}/artifacts/nope.png`, await call("GET", `/jobs/${id}/artifacts/nope.png`), 404);
      // One long job runs, one waits (max-queue 1): the next is refused; the
      // waiting one has no results yet.
      const a = JSON.parse((await call("POST", "/jobs", { body: longScene })).text).jobID;
      for (let i = 0; i < 100; i++) {
        if (JSON.parse((await call("GET", `/jobs/${a}`)).text).status === "running") break;
        await new Promise((res) => setTimeout(res, 50));
      }
      const b = JSON.parse((await call("POST", "/jobs", { body: longScene.replace("live-long", "live-wait") })).text).jobID;
      r = await call("POST", "/jobs", { body: longScene.replace("live-long", "live-refused") });
      conforms("POST", "/jobs", r, r.status === 429 ? 429 : 503);
      conforms("GET", `/jobs/${b}/results`, await call("GET", `/jobs/${b}/results`), 409);
      conforms("DELETE", `/jobs/${b}`, await call("DELETE", `/jobs/${b}`), 200);
      conforms("DELETE", `/jobs/${a}`, await call("DELETE", `/jobs/${a}`), 200);
      conforms("DELETE", `/jobs/${id}`, await call("DELETE", `/jobs/${id}`), 200);
    }
  }
} catch (e) {
  ok(false, "live requests ran", e.stack);
} finally {
  daemon.kill("SIGTERM");
  const code = await new Promise((res) => {
    if (daemon.exitCode !== null) res(daemon.exitCode);
    const t = setTimeout(() => { daemon.kill("SIGKILL"); res(-1); }, 15000);
    daemon.on("exit", (c) => { clearTimeout(t); res(c); });
  });
  ok(code === 0, `daemon exits 0 on SIGTERM (got ${code})`);
  if (failed) console.log(`daemon stderr:\n${stderr.slice(-2000)}`);
  fs.rmSync(dir, { recursive: true, force: true });
}
console.log(`schema live: ${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
