// The web page in Debian's chromium (headless), driven by playwright-core
// (no browser download: executablePath is the Debian binary), against the
// real daemon on loopback with a fresh SQLite file. Two rounds:
//  1. no auth: submit a geometric sweep from the form (queued behind another
//     job, so every event of it is seen), events arrive and the progress bar
//     moves, the efficiency plot has one point per sweep value and the
//     optimum marked; a client-side check and a server 422 shown at their
//     fields; two jobs compared; the job list filtered and paged by its URL;
//     a page on a second origin calls the API through CORS and embeds one
//     job's view; keyboard reachability, labels, a phone-sized viewport.
//  2. auth on: the page asks for the token (kept in sessionStorage only),
//     then submit/watch/plot work; the second origin calls with the token.
// Screenshots go to OUT_DIR. Usage: node ui.mjs TUMBLER_BIN CHROMIUM OUT_DIR
import fs from "node:fs";
import http from "node:http";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";
import { startDaemon, checker, sleep } from "./daemon.mjs";

const here = path.dirname(fileURLToPath(import.meta.url));
const examples = path.join(here, "..", "..", "schema", "examples");
const bin = path.resolve(process.argv[2] || "");
const exe = process.argv[3] || "/usr/bin/chromium";
const out = path.resolve(process.argv[4] || "browser-shots");
fs.mkdirSync(out, { recursive: true });
const { ok, finish } = checker("browser_ui");
const sweepScene = JSON.parse(fs.readFileSync(path.join(examples, "geometric-fill-sweep.json"), "utf8"));
const TOKEN = "browser-test-token-5b1f";

// A second origin: serves one page that imports the daemon's /client.js,
// lists jobs through CORS and embeds one job's view in an iframe.
function startOrigin() {
  return new Promise((resolve) => {
    const srv = http.createServer((req, res) => {
      const u = new URL(req.url, "http://x");
      const api = u.searchParams.get("api"), job = u.searchParams.get("job");
      res.writeHead(200, { "Content-Type": "text/html; charset=utf-8" });
      res.end(`<!doctype html><html><body><h1>Plant tool</h1><p id="out">…</p>
<iframe id="embed" title="job view" width="900" height="700" src="${api}/ui/jobs/${job}?embed=1"></iframe>
<script type="module">
import { Tumbler } from "${api}/client.js";
const token = location.hash.slice(1) || null;
const t = new Tumbler({ base: "${api}", token });
try {
  const list = await t.listJobs({ state: "successful", parent: "none", limit: 5 });
  const job = await t.getJob("${job}");
  document.getElementById("out").textContent = "jobs:" + list.jobs.length + " status:" + job.status;
} catch (e) { document.getElementById("out").textContent = "error:" + e.status + ":" + e.message; }
</script></body></html>`);
    });
    srv.listen(0, "127.0.0.1", () => resolve({ srv, origin: `http://127.0.0.1:${srv.address().port}` }));
  });
}

const userDir = fs.mkdtempSync(path.join(out, "profile-"));
const browser = await chromium.launchPersistentContext(userDir, {
  executablePath: exe,
  headless: true,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  viewport: { width: 1280, height: 800 },
});
const consoleErrors = [];
async function newPage(vp = { width: 1280, height: 800 }) {
  const p = await browser.newPage();
  p.setDefaultTimeout(60000); /* the shared machine can be very loaded */
  await p.setViewportSize(vp);
  p.on("pageerror", (e) => consoleErrors.push(String(e)));
  return p;
}
const shot = (p, name, full = true) => p.screenshot({ path: path.join(out, name), fullPage: full });
async function post(base, scene, token) {
  const r = await fetch(base + "/jobs", { method: "POST", body: JSON.stringify(scene),
    headers: { "Content-Type": "application/json", ...(token ? { Authorization: `Bearer ${token}` } : {}) } });
  return r.json();
}
async function waitDone(base, id, token) {
  for (let i = 0; i < 1200; i++) {
    const j = await (await fetch(`${base}/jobs/${id}`, { headers: token ? { Authorization: `Bearer ${token}` } : {} })).json();
    if (["successful", "failed", "dismissed"].includes(j.status)) return j;
    await sleep(50);
  }
  return null;
}
// Sets a form field by its JSON pointer and leaves it (the change event).
async function setField(page, ptr, value) {
  const sel = `[name="${ptr}"]`;
  const tag = await page.$eval(sel, (e) => e.tagName);
  if (tag === "SELECT") await page.selectOption(sel, String(value));
  else await page.fill(sel, String(value));
  await page.focus(sel);
  await page.keyboard.press("Tab");
}

// ============================== round 1: no auth ==============================
{
  const { srv, origin } = await startOrigin();
  const d = await startDaemon(bin, ["--workers", "1", "--cors-origin", origin]);
  const base = d.base;
  const page = await newPage();

  // GET / as a browser: the page; the job list view, empty
  const resp = await page.goto(base + "/");
  ok(resp.status() === 200 && /text\/html/.test(resp.headers()["content-type"]), "GET / in a browser: 200 text/html");
  await page.waitForSelector("#job-list");
  ok((await page.$$("#job-list tr[data-id]")).length === 0, "empty store: no job rows");

  // keyboard: the first Tab reaches the skip link, then the nav links
  await page.keyboard.press("Tab");
  ok(await page.evaluate(() => document.activeElement.className === "skip"), "Tab 1: skip link");
  await page.keyboard.press("Tab"); await page.keyboard.press("Tab");
  ok(await page.evaluate(() => document.activeElement.textContent === "Submit"), "Tab 3: the Submit link");
  await page.keyboard.press("Enter");
  await page.waitForSelector("#scene-form [name='/fill/level']");
  ok(page.url().endsWith("/ui/submit"), "Enter on the link opens the submit view", page.url());

  // every control of the form has a label
  const unlabelled = await page.$$eval("#main input, #main select, #main textarea, #main button", (els) =>
    els.filter((e) => !(e.labels && e.labels.length) && !e.getAttribute("aria-label") && !(e.tagName === "BUTTON" && e.textContent.trim()))
      .map((e) => e.outerHTML.slice(0, 80)));
  ok(unlabelled.length === 0, "submit view: every control labelled", unlabelled.join("\n"));

  // A long blocker keeps the single worker busy until the page watches the
  // form's job (then it is cancelled), so every event of that job is seen.
  const blocker = await post(base, { ...sweepScene, label: "blocker", rotation: { revolutions: 400 } });
  await page.goto(base + "/ui/submit?example=geometric-fill-sweep");
  await page.waitForSelector("[name='/rotation/revolutions']");
  ok(await page.$eval("#example", (e) => e.value) === "geometric-fill-sweep", "example chosen from the URL");
  ok(await page.$eval("[name='/sweep/step']", (e) => e.value) === "0.05", "sweep step filled from the example");
  await setField(page, "/label", "form sweep, square");
  await setField(page, "/rotation/revolutions", "20");
  await setField(page, "/sweep/step", "0.025");
  const nSweep = Math.round((0.95 - 0.05) / 0.025) + 1;
  // edit as JSON shows the scene built by the form
  await page.click("#edit-json");
  const asJson = JSON.parse(await page.$eval("#scene-json", (e) => e.value));
  ok(asJson.sweep.step === 0.025 && asJson.rotation.revolutions === 20 && asJson.label === "form sweep, square",
    "edit as JSON: the form's values", JSON.stringify(asJson));
  await page.click("#edit-json");
  await shot(page, "01-submit-form.png");
  await page.focus("#submit");
  await page.keyboard.press("Enter");
  await page.waitForSelector("#job-progress");
  const jobUrl = page.url();
  const jobId = jobUrl.split("/").pop();
  ok(/\/ui\/jobs\/[0-9a-f]+$/.test(jobUrl), "submit leads to the job view", jobUrl);
  await page.waitForFunction(() => /"status":"accepted"/.test(document.querySelector("#events li")?.textContent || ""));
  ok((await (await fetch(`${base}/jobs/${blocker.id}`, { method: "DELETE" })).json()).status === "dismissed",
    "the blocker is cancelled once the page watches the queued job");
  // sample the progress bar until the job ends
  const seen = [];
  for (let i = 0; i < 1200; i++) {
    const [v, st] = await page.evaluate(() => [document.getElementById("job-progress").value,
      document.getElementById("job-status").textContent]);
    if (seen[seen.length - 1] !== v) seen.push(v);
    if (i === 5) await shot(page, "02-job-watching.png", false);
    if (["successful", "failed", "dismissed"].includes(st)) break;
    await sleep(25);
  }
  ok(seen.filter((v) => v > 0 && v < 100).length >= 2 && seen[seen.length - 1] === 100,
    "the progress bar moved through at least two values to 100", seen.join(","));
  ok(await page.$eval("#job-status", (e) => e.textContent) === "successful", "job view: successful");
  const evCount = await page.$$eval("#events li", (l) => l.map((e) => e.className));
  ok(evCount.filter((c) => c.includes("ev-point")).length === nSweep, `events: ${nSweep} point events shown`, evCount.length);
  ok(evCount[0].includes("ev-status") && evCount[evCount.length - 1].includes("ev-status"), "events: status first and last");
  await page.waitForSelector("figure[data-series='sweep'] svg");
  const pts = await page.$$eval("figure[data-series='sweep'] svg circle.point", (c) => c.length);
  ok(pts === nSweep, `efficiency plot: ${nSweep} points (one per sweep value)`, pts);
  ok(await page.$("figure[data-series='sweep'] svg .marker.optimum") !== null, "efficiency plot: optimum marked");
  ok(await page.$("figure[data-series='sweep'] svg .marker.core-onset") !== null, "efficiency plot: core onset marked");
  const optText = await page.$eval("figure[data-series='sweep'] svg .marker.optimum text", (e) => e.textContent);
  const res = await (await fetch(`${base}/jobs/${jobId}/results`)).json();
  ok(optText === `optimum ${Number(res.sweep.optimum.value.toPrecision(3))}`, "optimum label is the result's optimum", optText);
  await shot(page, "03-job-sweep.png");
  // the README figure: the job view at 1280x800, top of the page
  await page.evaluate(() => window.scrollTo(0, 0));
  await shot(page, "readme-sweep.png", false);

  // client-side check and a server 422 at their fields
  await page.goto(base + "/ui/submit?example=geometric-circle");
  await page.waitForSelector("[name='/fill/level']");
  let requests = 0;
  page.on("request", (r) => { if (r.method() === "POST") requests++; });
  await setField(page, "/resolution/cells", "2");
  await page.click("#submit");
  const clientErr = await page.$eval(".field[data-pointer='/resolution/cells'] .err", (e) => e.textContent);
  ok(/at least 4/.test(clientErr) && requests === 0, "client-side check at /resolution/cells, nothing sent", `${clientErr} (${requests} POST)`);
  await setField(page, "/resolution/cells", "64");
  await setField(page, "/material/dynamic_angle", "40");
  await page.click("#submit");
  await page.waitForSelector(".field[data-pointer='/material/static_angle'].invalid");
  const srvErr = await page.$eval(".field[data-pointer='/material/static_angle'] .err", (e) => e.textContent);
  ok(/dynamic angle/.test(srvErr) && requests === 1, "server 422 shown at /material/static_angle", srvErr);
  ok(await page.evaluate(() => document.activeElement.name) === "/material/static_angle", "focus moved to the field in error");
  await shot(page, "04-422-at-field.png");

  // compare two jobs from the list
  const tri = await post(base, { ...sweepScene, label: "triangle sweep", container: { shape: "regular_polygon", sides: 3, radius: 0.1 } });
  await waitDone(base, tri.id);
  await waitDone(base, blocker.id);
  await page.goto(base + "/ui/jobs?label=" + encodeURIComponent("triangle sweep"));
  await page.waitForSelector("#job-list");
  ok((await page.$$("#job-list tr[data-id]")).length === 1, "list filtered by label from the URL: 1 row");
  ok(await page.$eval("#flt-label", (e) => e.value) === "triangle sweep", "the filter form shows the URL's filter");
  await page.goto(base + "/ui/jobs?engine=geometric&sort=-created&limit=2");
  await page.waitForSelector("#job-list");
  const page1 = await page.$$eval("#job-list tr[data-id]", (r) => r.map((e) => e.dataset.id));
  ok(page1.length === 2 && page1[0] === tri.id && page1[1] === jobId, "list ?sort=-created&limit=2: the two newest", page1.join(","));
  ok(await page.$("#next-page") !== null, "list: a next-page link");
  await page.click("#next-page");
  await page.waitForFunction(() => location.search.includes("cursor="));
  await page.waitForSelector("#job-list tr[data-id]");
  const page2 = await page.$$eval("#job-list tr[data-id]", (r) => r.map((e) => e.dataset.id));
  const all = (await (await fetch(`${base}/jobs?limit=100`)).json()).jobs.map((j) => `${j.id}:${j.label}`);
  ok(page2.length === 1 && page2[0] === blocker.id && /cursor=/.test(page.url()), "page 2 (cursor in the URL): the blocker",
    `${page2.join(",")} of ${all.join(" ")}`);
  await page.goto(base + "/ui/jobs?state=failed");
  await page.waitForSelector("#job-list");
  ok((await page.$$("#job-list tr[data-id]")).length === 0, "list ?state=failed: no rows");
  await page.goto(base + "/ui/jobs?engine=geometric");
  await page.waitForSelector("#job-list tr[data-id]");
  await page.check(`#job-list tr[data-id='${jobId}'] input.pick`);
  await page.check(`#job-list tr[data-id='${tri.id}'] input.pick`);
  await shot(page, "05-job-list.png");
  await page.click("#compare-selected");
  await page.waitForSelector("#compare-table");
  await page.waitForSelector("figure[data-series='sweep'] svg");
  const cols = await page.$$eval("#compare-table tr:first-child th", (t) => t.length);
  ok(cols === 3 && /ids=/.test(page.url()), "compare: a table with two job columns", `${cols} ${page.url()}`);
  const cmpPts = await page.$$eval("figure[data-series='sweep'] svg circle.point", (c) => c.length);
  ok(cmpPts === nSweep + 19, `compare: both sweeps overlaid (${nSweep} + 19 points)`, cmpPts);
  await shot(page, "06-compare.png");

  // snapshots with a revolution slider, moved by keyboard
  const snapScene = JSON.parse(fs.readFileSync(path.join(examples, "geometric-triangle-snapshots.json"), "utf8"));
  const sj = await post(base, snapScene);
  await waitDone(base, sj.id);
  await page.goto(`${base}/ui/jobs/${sj.id}`);
  await page.waitForSelector("#rev-slider");
  await page.waitForFunction(() => document.getElementById("snapshot").complete && document.getElementById("snapshot").naturalWidth > 0);
  const cap0 = await page.textContent("#snapshot-caption");
  ok(await page.$eval("#rev-slider", (e) => e.max) === "3" && /^revolution 0 /.test(cap0), "snapshots: a slider over 4 revolutions", cap0);
  await page.focus("#rev-slider");
  await page.keyboard.press("ArrowRight");
  await page.keyboard.press("ArrowRight");
  await page.waitForFunction(() => /^revolution 2 /.test(document.getElementById("snapshot-caption").textContent));
  const nat = await page.$eval("#snapshot", (e) => [e.naturalWidth, e.naturalHeight]);
  ok(nat[0] >= 384 && nat[1] > nat[0] * 0.9, "snapshot: scaled up, with legend and caption under the field", nat.join("x"));
  await shot(page, "05b-snapshots.png");

  // a phone-sized viewport: the job view fits its width
  const phone = await newPage({ width: 390, height: 844 });
  await phone.goto(`${base}/ui/jobs/${jobId}`);
  await phone.waitForSelector("figure[data-series='sweep'] svg");
  const overflow = await phone.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  ok(overflow <= 1, "phone viewport (390 px): no sideways scrolling", overflow);
  await shot(phone, "07-phone-job.png");
  await phone.close();

  // the second origin: API through CORS and the embedded job view
  const other = await newPage();
  await other.goto(`${origin}/?api=${encodeURIComponent(base)}&job=${jobId}`);
  await other.waitForFunction(() => document.getElementById("out").textContent !== "…");
  const txt = await other.textContent("#out");
  ok(txt === "jobs:3 status:successful", "second origin: client.js lists jobs and reads one through CORS", txt);
  const frame = other.frameLocator("#embed");
  await frame.locator("figure[data-series='sweep'] svg circle.point").first().waitFor();
  ok(await frame.locator("header").isHidden(), "embed=1: the page chrome is hidden");
  ok(await frame.locator("figure[data-series='sweep'] svg circle.point").count() === nSweep, "embedded view: the plot");
  await shot(other, "08-second-origin.png");
  // an origin that is not configured gets no CORS header
  const foreign = await fetch(`${base}/jobs`, { headers: { Origin: "http://evil.example" } });
  ok(!foreign.headers.get("access-control-allow-origin"), "an unlisted origin gets no Access-Control-Allow-Origin");
  await other.close();
  await page.close();
  ok((await d.stop()) === 0, "round 1: daemon exits 0", d.log().slice(-400));
  srv.close();
}

// ============================== round 2: auth on ==============================
{
  const { srv, origin } = await startOrigin();
  const d = await startDaemon(bin, ["--workers", "1", "--cors-origin", origin], { token: TOKEN });
  const base = d.base;
  const page = await newPage();
  ok((await fetch(`${base}/jobs`)).status === 401, "auth on: GET /jobs without a token is 401");
  const r = await page.goto(base + "/");
  ok(r.status() === 200, "auth on: the page itself loads without a token");
  await page.waitForSelector("#token-dialog[open]");
  ok(await page.evaluate(() => document.activeElement.id) === "token-input", "the token dialog has focus");
  await shot(page, "09-token-dialog.png", false);
  await page.keyboard.type(TOKEN);
  await page.keyboard.press("Enter");
  await page.waitForSelector("#job-list");
  const store = await page.evaluate(() => ({ s: sessionStorage.getItem("tumbler-token"), l: localStorage.length, c: document.cookie }));
  ok(store.s === TOKEN && store.l === 0 && store.c === "", "token in sessionStorage only (no localStorage, no cookie)", JSON.stringify(store));
  await page.goto(base + "/ui/submit?example=geometric-circle");
  await page.waitForSelector("[name='/fill/level']");
  ok(await page.$("#token-dialog[open]") === null, "the token is kept for the session (no second prompt)");
  await page.click("#submit");
  await page.waitForSelector("#job-progress");
  await page.waitForFunction(() => document.getElementById("job-status").textContent === "successful", null, { timeout: 60000 });
  await page.waitForSelector("figure[data-series='interface'] svg .series.model");
  ok(true, "auth on: submit, events and plots (with the fitted curve) work");
  const jobId = page.url().split("/").pop();
  await shot(page, "10-auth-job.png");
  // a fresh session is asked again
  const p2 = await browser.newPage();
  await p2.goto(base + "/ui/jobs");
  await p2.waitForSelector("#token-dialog[open]");
  await p2.fill("#token-input", "wrong-token");
  await p2.keyboard.press("Enter");
  await p2.waitForFunction(() => sessionStorage.getItem("tumbler-token") === "wrong-token" &&
    document.getElementById("token-dialog").open && !document.getElementById("job-list"));
  ok(true, "a wrong token: asked again, nothing shown");
  await p2.close();
  const other = await newPage();
  await other.goto(`${origin}/?api=${encodeURIComponent(base)}&job=${jobId}#${TOKEN}`);
  await other.waitForFunction(() => document.getElementById("out").textContent !== "…");
  const txt = await other.textContent("#out");
  ok(txt === "jobs:1 status:successful", "auth on, second origin: calls with the token through CORS", txt);
  const other2 = await newPage();
  await other2.goto(`${origin}/?api=${encodeURIComponent(base)}&job=${jobId}`);
  await other2.waitForFunction(() => document.getElementById("out").textContent !== "…");
  ok((await other2.textContent("#out")).startsWith("error:401"), "auth on, second origin without a token: 401");
  await other.close();
  await other2.close();
  await page.close();
  ok((await d.stop()) === 0, "round 2: daemon exits 0", d.log().slice(-400));
  srv.close();
}

ok(consoleErrors.length === 0, "no uncaught errors in the pages", consoleErrors.join("\n"));
await browser.close();
fs.rmSync(userDir, { recursive: true, force: true });
console.log(`screenshots in ${out}`);
finish();
