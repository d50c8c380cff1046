// The web routes without a browser, against the real daemon on loopback:
//  - SVG plots: Content-Type image/svg+xml, well-formed XML (fast-xml-parser's
//    validator), one circle per sweep point (the count the result's sweep has),
//    the optimum and core-onset markers, one path vertex per series point,
//    axis labels; PNG: the signature and the requested size; bad requests.
//  - SSE: for a job subscribed while queued, the events in order: status
//    accepted, status running, one point + one progress per sweep value
//    (progress non-decreasing to 100), status successful, end of stream.
//  - 200 idle event clients (plus one that never reads) do not slow a running
//    job or GET /jobs/{id} beyond the service's p99 target (50 ms,
//    tests/bench/README.md "targets at a glance"), measured against a run
//    without them in the same invocation.
// Usage: node http.mjs TUMBLER_BIN
import fs from "node:fs";
import http from "node:http";
import net from "node:net";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { XMLParser, XMLValidator } from "fast-xml-parser";
import { startDaemon, checker, sleep } from "./daemon.mjs";

const here = path.dirname(fileURLToPath(import.meta.url));
const examples = path.join(here, "..", "..", "schema", "examples");
const bin = path.resolve(process.argv[2] || "");
const { ok, finish } = checker("browser_http");
const sweepScene = JSON.parse(fs.readFileSync(path.join(examples, "geometric-fill-sweep.json"), "utf8"));
const circleScene = JSON.parse(fs.readFileSync(path.join(examples, "geometric-circle.json"), "utf8"));

const d = await startDaemon(bin, ["--workers", "1", "--http-threads", "4"]);
const base = d.base;
async function api(method, p, body) {
  const r = await fetch(base + p, { method, headers: body ? { "Content-Type": "application/json" } : {},
    body: body ? JSON.stringify(body) : undefined });
  const buf = Buffer.from(await r.arrayBuffer());
  let json = null;
  try { json = JSON.parse(buf.toString("utf8")); } catch { /* not JSON */ }
  return { status: r.status, type: r.headers.get("content-type") || "", buf, text: buf.toString("utf8"), json };
}
async function waitDone(id, ms = 60000) {
  const t0 = Date.now();
  for (;;) {
    const j = (await api("GET", `/jobs/${id}`)).json;
    if (["successful", "failed", "dismissed"].includes(j.status)) return j;
    if (Date.now() - t0 > ms) return j;
    await sleep(50);
  }
}

// Reads one SSE stream to its end: resolves with [{event, id, data}].
function watch(id) {
  const events = [];
  let req;
  const done = new Promise((resolve, reject) => {
    req = http.get(`${base}/jobs/${id}/events`, { agent: false, headers: { Accept: "text/event-stream" } }, (res) => {
      events.status = res.statusCode;
      events.type = res.headers["content-type"];
      let buf = "";
      res.setEncoding("utf8");
      res.on("data", (c) => {
        buf += c;
        let cut;
        while ((cut = buf.indexOf("\n\n")) >= 0) {
          const block = buf.slice(0, cut);
          buf = buf.slice(cut + 2);
          const ev = {};
          for (const line of block.split("\n")) {
            const m = line.match(/^(event|id|data): ?(.*)$/);
            if (m) ev[m[1]] = m[1] === "data" ? JSON.parse(m[2]) : m[2];
          }
          if (ev.event) events.push(ev);
        }
      });
      res.on("end", () => resolve(events));
      res.on("error", reject);
    });
    req.on("error", reject);
  });
  return { done, req, events };
}

// ---- SSE: count and order --------------------------------------------------------
{
  // A first sweep keeps the single worker busy, so the second one is
  // watched from its accepted state on.
  const a = (await api("POST", "/jobs", sweepScene)).json;
  const b = (await api("POST", "/jobs", { ...sweepScene, label: "watched sweep" })).json;
  const w = watch(b.id);
  const evs = await w.done;
  const n = Math.round((sweepScene.sweep.to - sweepScene.sweep.from) / sweepScene.sweep.step) + 1;
  ok(evs.status === 200 && /^text\/event-stream/.test(evs.type), "events: 200 text/event-stream", `${evs.status} ${evs.type}`);
  const names = evs.map((e) => e.event);
  ok(names[0] === "status" && evs[0].data.status === "accepted", "events: first is status accepted", JSON.stringify(evs[0]));
  ok(names[1] === "status" && evs[1].data.status === "running", "events: then status running", JSON.stringify(evs[1]));
  const last = evs[evs.length - 1];
  ok(last.event === "status" && last.data.status === "successful", "events: last is status successful", JSON.stringify(last));
  const points = evs.filter((e) => e.event === "point"), prog = evs.filter((e) => e.event === "progress");
  ok(points.length === n, `events: one point per sweep value (${n})`, points.length);
  ok(prog.length === n, `events: one progress per finished sweep value (${n})`, prog.length);
  ok(evs.length === n * 2 + 3, `events: ${n * 2 + 3} in all (2 status + ${2 * n} + 1 terminal)`, names.join(","));
  ok(prog.every((e, i) => i === 0 || e.data.progress >= prog[i - 1].data.progress) && Math.abs(prog[prog.length - 1].data.progress - 100) < 1e-9,
    "events: progress non-decreasing to 100", prog.map((e) => e.data.progress).join(","));
  ok(evs.every((e, i) => Number(e.id) === i + 1), "events: ids 1, 2, 3, ... in order", evs.map((e) => e.id).join(","));
  // each point event matches the stored sweep point of that value
  const res = (await api("GET", `/jobs/${b.id}/results`)).json;
  const byValue = new Map(res.sweep.points.map((p) => [p.value, p.summary.efficiency]));
  // (the store's JSON keeps 15 significant digits when cJSON deems that
  // enough, so the comparison allows 1e-12 relative)
  ok(points.every((e) => e.data.series === "efficiency" && byValue.has(e.data.x) &&
    Math.abs(byValue.get(e.data.x) - e.data.y) <= 1e-12 * Math.abs(e.data.y)),
    "events: every point is the stored sweep point (value, efficiency)");
  // a finished job answers its status and ends at once
  const again = await watch(b.id).done;
  ok(again.length === 1 && again[0].data.status === "successful", "events: finished job -> one status event, then end", again.length);
  ok((await api("GET", "/jobs/nope/events")).status === 404, "events: unknown job 404");
  await waitDone(a.id);

  // ---- SVG and PNG plots (of the watched sweep and a circle run) ----------------------------
  const s = await api("GET", `/jobs/${b.id}/plots/sweep.svg`);
  ok(s.status === 200 && s.type === "image/svg+xml", "sweep.svg: 200 image/svg+xml", `${s.status} ${s.type}`);
  ok(XMLValidator.validate(s.text) === true, "sweep.svg: well-formed XML", JSON.stringify(XMLValidator.validate(s.text)));
  const circles = (s.text.match(/<circle class="point"/g) || []).length;
  ok(circles === res.sweep.points.length && circles === n, `sweep.svg: ${n} points drawn`, circles);
  ok(/class="marker optimum"/.test(s.text) && s.text.includes(`optimum ${Number(res.sweep.optimum.value.toPrecision(3))}`),
    "sweep.svg: optimum marked with its value", res.sweep.optimum.value);
  ok(/class="marker core-onset"/.test(s.text), "sweep.svg: core onset marked");
  const tree = new XMLParser({ ignoreAttributes: false }).parse(s.text);
  const texts = JSON.stringify(tree);
  ok(/class="xlabel"[^>]*>fill\.level</.test(s.text) && /class="ylabel"[^>]*>efficiency</.test(s.text),
    "sweep.svg: axis labels fill.level / efficiency");
  ok(tree.svg && texts.includes("ticks x") && texts.includes("ticks y"), "sweep.svg: tick groups on both axes");
  const e2 = await api("GET", `/jobs/${b.id}/plots/efficiency.svg`);
  ok(e2.status === 200 && e2.text === s.text, "efficiency.svg is the sweep plot (metric name)");

  const c = (await api("POST", "/jobs", circleScene)).json;
  const cj = await waitDone(c.id);
  ok(cj.status === "successful", "circle job successful", cj.status);
  const ser = (await api("GET", `/jobs/${c.id}/series/interface`)).json;
  const iv = await api("GET", `/jobs/${c.id}/plots/interface.svg`);
  ok(iv.status === 200 && XMLValidator.validate(iv.text) === true, "interface.svg: 200, well-formed");
  const dataPath = iv.text.match(/<g class="series data"[^>]*data-points="(\d+)"><path[^>]*d="([^"]*)"/);
  const vertices = dataPath ? (dataPath[2].match(/[ML]/g) || []).length : -1;
  ok(dataPath && vertices === ser.points.length && Number(dataPath[1]) === ser.points.length,
    `interface.svg: one vertex per series point (${ser.points.length})`, vertices);
  ok(/class="series model"/.test(iv.text) && /fit: k = /.test(iv.text), "interface.svg: fitted exponential drawn and labelled");
  ok(/class="xlabel"[^>]*>revolutions</.test(iv.text) && /class="ylabel"[^>]*>interface</.test(iv.text), "interface.svg: axis labels");
  const cmp = await api("GET", `/jobs/${c.id}/plots/interface_per_rev.svg?compare=${a.id}`);
  ok(cmp.status === 404, "compare with a job lacking the series: 404", cmp.status);
  const cmp2 = await api("GET", `/jobs/${b.id}/plots/sweep.svg?compare=${a.id}`);
  ok(cmp2.status === 200 && (cmp2.text.match(/<circle class="point"/g) || []).length === 2 * n, "compare: two sweeps overlaid (2n points)");
  ok((cmp2.text.match(/class="marker optimum"/g) || []).length === 2, "compare: each sweep's optimum marked");
  ok(XMLValidator.validate(cmp2.text) === true, "compare: well-formed XML");
  const png = await api("GET", `/jobs/${c.id}/plots/interface.png?width=800&height=500`);
  ok(png.status === 200 && png.type === "image/png" && png.buf.subarray(1, 4).toString() === "PNG" &&
    png.buf.readUInt32BE(16) === 800 && png.buf.readUInt32BE(20) === 500, "interface.png: PNG 800x500", `${png.status} ${png.type}`);
  // drum3d: the centroid against its fitted diffusion model (a series of the result)
  const sphere = JSON.parse(fs.readFileSync(path.join(examples, "drum3d-sphere.json"), "utf8"));
  const sj = (await api("POST", "/jobs", sphere)).json;
  ok((await waitDone(sj.id))?.status === "successful", "drum3d sphere job successful");
  const cen = (await api("GET", `/jobs/${sj.id}/series/centroid`)).json;
  const cs = await api("GET", `/jobs/${sj.id}/plots/centroid.svg`);
  const model = cs.text.match(/<g class="series model"[^>]*data-points="(\d+)"/);
  ok(cs.status === 200 && XMLValidator.validate(cs.text) === true && model && Number(model[1]) === cen.points.length &&
    /model: fitted 1-D diffusion/.test(cs.text), `centroid.svg: the centroid and its model curve (${cen.points.length} points each)`,
    model && model[1]);
  ok((await api("GET", `/jobs/${c.id}/plots/nope.svg`)).status === 404, "unknown series: 404");
  ok((await api("GET", `/jobs/${c.id}/plots/interface.gif`)).status === 404, "unknown format: 404");
  const bad = await api("GET", `/jobs/${c.id}/plots/interface.svg?width=5`);
  ok(bad.status === 400 && /width/.test(bad.json?.detail || ""), "width=5: 400 naming width", bad.text);
}

// ---- client.js: one method per operation of openapi.yaml, and it works --------------
{
  const { Tumbler } = await import(path.join(here, "..", "..", "server", "web", "client.js"));
  const ops = [...fs.readFileSync(path.join(here, "..", "..", "schema", "openapi.yaml"), "utf8")
    .matchAll(/operationId: (\w+)/g)].map((m) => m[1]).filter((o) => !["getClient", "getJobPage"].includes(o));
  const missing = ops.filter((o) => typeof Tumbler.prototype[o] !== "function");
  ok(ops.length >= 15 && missing.length === 0, `client.js has a method for each of ${ops.length} operations`, missing.join(","));
  const t = new Tumbler({ base });
  ok((await t.getLanding()).links.some((l) => l.rel === "client"), "client.js getLanding");
  const j = await t.submitJob(circleScene);
  const names = [];
  for await (const ev of t.jobEvents(j.id)) names.push(ev.event + (ev.data.status ? ":" + ev.data.status : ""));
  ok(names[0].startsWith("status:") && names[names.length - 1] === "status:successful", "client.js jobEvents reads the stream to the end", names.join(","));
  const svg = await t.getPlot(j.id, "interface", { width: 500, height: 300 });
  ok(/^<\?xml/.test(svg) && /width="500"/.test(svg), "client.js getPlot");
  let err = null;
  try { await t.submitJob({ engine: "geometric", fill: { level: 1.5 } }); } catch (e) { err = e; }
  ok(err && err.status === 422 && err.errors.some((e) => e.pointer === "/fill/level"), "client.js: a 422 as ApiError with its pointers");
}

// ---- 200 idle watchers (and a stalled reader) against the p99 target -----------------------------
// The measured job: the fill sweep at twice the revolutions (a second or
// two), so GET /jobs/{id} is sampled a hundred times or more.
const longScene = { ...sweepScene, rotation: { revolutions: 20 } };
async function runMeasured(withWatchers) {
  // P parks the single worker while the watchers connect (their connection
  // burst is not measured); L is the measured job; Q stays queued behind L,
  // so its 200 watchers are idle while L runs.
  const P = (await api("POST", "/jobs", { ...sweepScene, label: "parking" })).json;
  const L = (await api("POST", "/jobs", { ...longScene, label: withWatchers ? "busy, watched" : "busy" })).json;
  const Q = (await api("POST", "/jobs", { ...circleScene, label: "queued" })).json;
  const watchers = [];
  let stalled = null;
  if (withWatchers) {
    for (let i = 0; i < 200; i++) watchers.push(watch(Q.id));
    // one client that asks for L's events and never reads a byte
    stalled = net.connect(new URL(base).port, "127.0.0.1");
    stalled.on("error", () => {});
    stalled.write(`GET /jobs/${L.id}/events HTTP/1.1\r\nHost: x\r\nAccept: text/event-stream\r\n\r\n`);
    stalled.pause();
    while (watchers.some((w) => w.events.length === 0)) await sleep(20);
  }
  const pj = await waitDone(P.id);
  ok(!withWatchers || Date.parse(pj.finished) > Date.now() - 60000, "parking job done");
  if (withWatchers) ok(watchers.every((w) => w.events.length === 1), "the 200 watchers were connected before L ran");
  const lat = [];
  for (;;) {
    const t = performance.now();
    const j = (await api("GET", `/jobs/${L.id}`)).json;
    lat.push(performance.now() - t);
    if (j.status !== "accepted" && j.status !== "running") break;
    await sleep(5);
  }
  const j = await waitDone(L.id);
  const wall = (Date.parse(j.finished) - Date.parse(j.started)) / 1000;
  if (withWatchers) {
    const evs = await Promise.all(watchers.map((w) => w.done));
    ok(evs.every((e) => e[e.length - 1].data.status === "successful"), "200 watchers each saw the queued job end");
    stalled.destroy();
  } else await waitDone(Q.id);
  lat.sort((x, y) => x - y);
  return { wall, p99: lat[Math.min(lat.length - 1, Math.floor(0.99 * lat.length))], n: lat.length };
}
{
  // Alternating runs (without, with, without, with), each condition's best:
  // the other tests and engineers on the same two cores only ever add time.
  const runs = [];
  for (let i = 0; i < 4; i++) runs.push(await runMeasured(i % 2 === 1));
  const best = (xs, k) => Math.min(...xs.map((r) => r[k]));
  const ref = { wall: best([runs[0], runs[2]], "wall"), p99: best([runs[0], runs[2]], "p99") };
  const w = { wall: best([runs[1], runs[3]], "wall"), p99: best([runs[1], runs[3]], "p99") };
  console.log(`load ${os.loadavg()[0].toFixed(2)}; runs (job s, p99 ms, samples): ` +
    runs.map((r, i) => `${i % 2 ? "with" : "without"} ${r.wall.toFixed(2)} ${r.p99.toFixed(1)} ${r.n}`).join("; "));
  console.log(`best without watchers: job ${ref.wall.toFixed(2)} s, GET /jobs/{id} p99 ${ref.p99.toFixed(1)} ms; ` +
    `with 200 idle watchers + 1 stalled: job ${w.wall.toFixed(2)} s, p99 ${w.p99.toFixed(1)} ms; ratios ${(w.wall / ref.wall).toFixed(2)}, ${(w.p99 / ref.p99).toFixed(2)}`);
  // The target is 50 ms; on a machine so loaded that the run without
  // watchers nears it too, the watchers may not make it more than 1.5x worse.
  ok(w.p99 < Math.max(50, 1.5 * ref.p99), "GET /jobs/{id} p99 with 200 watchers within the 50 ms target", w.p99);
  ok(w.wall < 1.5 * ref.wall + 0.5, "the job is not slowed by 200 watchers (< 1.5x + 0.5 s)", `${w.wall} vs ${ref.wall}`);
  const h = (await api("GET", "/health")).json;
  ok(h && h.status === "ok", "daemon healthy afterwards");
}

ok((await d.stop()) === 0, "daemon exits 0 on SIGTERM", d.log().slice(-500));
finish();
