// The Tumbler page: submit, watch, look, compare, browse. Every call goes
// through client.js (the public API); plots are the server's own SVG.
// Views by path: /ui/submit, /ui/jobs (list; filters in the query string),
// /ui/jobs/{id} (one job; ?embed=1 hides the page chrome), /ui/compare?ids=a,b.
import { Tumbler, ApiError } from "/client.js";

const TOKEN_KEY = "tumbler-token";
const api = new Tumbler({ token: sessionStorage.getItem(TOKEN_KEY) });
const main = document.getElementById("main");
let params = new URLSearchParams(location.search); // of the current view
if (params.get("embed") === "1") document.body.classList.add("embed");

// ---- small DOM helpers -----------------------------------------------------
function h(tag, attrs = {}, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (k === "text") e.textContent = v;
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const kid of kids.flat()) if (kid !== null && kid !== undefined)
    e.append(kid instanceof Node ? kid : document.createTextNode(String(kid)));
  return e;
}
const fmt = (v) => typeof v === "number" ? (Number.isInteger(v) ? String(v) : v.toPrecision(4)) : v === null ? "—" : String(v);
let uid = 0;
const nextId = (p) => `${p}-${++uid}`;

// ---- token: asked on a 401, kept in sessionStorage only ------------------------
function askToken() {
  return new Promise((resolve) => {
    const dlg = document.getElementById("token-dialog");
    const form = document.getElementById("token-form");
    const input = document.getElementById("token-input");
    form.onsubmit = (ev) => {
      ev.preventDefault();
      const t = input.value.trim();
      if (!t) return;
      sessionStorage.setItem(TOKEN_KEY, t);
      api.token = t;
      dlg.close();
      resolve();
    };
    dlg.showModal();
    input.focus();
  });
}
async function call(fn) {
  for (;;) {
    try { return await fn(); } catch (e) {
      if (e instanceof ApiError && e.status === 401) { await askToken(); continue; }
      throw e;
    }
  }
}
function showError(where, e) {
  where.append(h("p", { class: "errbox", role: "alert", text: `Error: ${e.message}` }));
}

// ---- router ------------------------------------------------------------------------
async function route() {
  const p = location.pathname.replace(/\/+$/, "");
  params = new URLSearchParams(location.search);
  main.replaceChildren();
  try {
    let m;
    if (p === "/ui/submit") await viewSubmit();
    else if ((m = p.match(/^\/ui\/jobs\/([^/]+)$/))) await viewJob(decodeURIComponent(m[1]));
    else if (p === "/ui/compare") await viewCompare();
    else await viewJobs();
  } catch (e) { showError(main, e); }
}
document.addEventListener("click", (ev) => {
  const a = ev.target.closest && ev.target.closest("a[href^='/ui']");
  if (!a || ev.ctrlKey || ev.metaKey || ev.shiftKey || a.target) return;
  ev.preventDefault();
  history.pushState(null, "", a.getAttribute("href"));
  route();
});
window.addEventListener("popstate", route);

// ---- schema helpers for the form --------------------------------------------------------
const schemaCache = {};
async function schemaOf(path) {
  if (!schemaCache[path]) schemaCache[path] = await call(() => api.getSchema(path));
  return schemaCache[path];
}
function getAt(obj, ptr) {
  let o = obj;
  for (const k of ptr.split("/").slice(1)) { if (o === undefined || o === null) return undefined; o = o[k]; }
  return o;
}
function setAt(obj, ptr, v) {
  const ks = ptr.split("/").slice(1);
  let o = obj;
  for (const k of ks.slice(0, -1)) { if (typeof o[k] !== "object" || o[k] === null) o[k] = {}; o = o[k]; }
  const last = ks[ks.length - 1];
  if (v === undefined) delete o[last]; else o[last] = v;
  // drop emptied objects so the scene stays minimal
  if (v === undefined && ks.length > 1) {
    const parent = getAt(obj, "/" + ks.slice(0, -1).join("/"));
    if (parent && typeof parent === "object" && !Object.keys(parent).length) setAt(obj, "/" + ks.slice(0, -1).join("/"), undefined);
  }
}
// One scalar check mirroring the schema keywords the form shows.
function checkValue(s, v) {
  if (v === undefined) return null;
  if (s.enum && !s.enum.includes(v)) return `must be one of ${s.enum.join(", ")}`;
  const t = s.type;
  if ((t === "number" || t === "integer") && (typeof v !== "number" || !Number.isFinite(v))) return "must be a number";
  if (t === "integer" && !Number.isInteger(v)) return "must be a whole number";
  if (typeof v === "number") {
    if (s.minimum !== undefined && v < s.minimum) return `must be at least ${s.minimum}`;
    if (s.maximum !== undefined && v > s.maximum) return `must be at most ${s.maximum}`;
    if (s.exclusiveMinimum !== undefined && v <= s.exclusiveMinimum) return `must be above ${s.exclusiveMinimum}`;
    if (s.exclusiveMaximum !== undefined && v >= s.exclusiveMaximum) return `must be below ${s.exclusiveMaximum}`;
  }
  if (t === "string" && typeof v === "string" && s.maxLength !== undefined && v.length > s.maxLength) return `at most ${s.maxLength} characters`;
  return null;
}
// Follows $ref (relative file + JSON pointer) within the schemas already
// loaded; returns [schema, path of the file it lives in].
function deref(s, ctx) {
  for (let i = 0; s && s.$ref && i < 10; i++) {
    const [file, frag = ""] = s.$ref.split("#");
    if (file) {
      const dir = ctx.includes("/") ? ctx.slice(0, ctx.lastIndexOf("/") + 1) : "";
      const parts = [];
      for (const seg of (dir + file).split("/")) { if (seg === "..") parts.pop(); else if (seg !== ".") parts.push(seg); }
      ctx = parts.join("/");
    }
    let t = schemaCache[ctx];
    for (const k of frag.split("/").slice(1)) t = t && t[k.replace(/~1/g, "/").replace(/~0/g, "~")];
    s = t;
  }
  return [s, ctx];
}
const simple = (s) => s && (s.enum || ["number", "integer", "string", "boolean"].includes(s.type));

// ---- submit ------------------------------------------------------------------------------
async function viewSubmit() {
  main.append(h("h2", { text: "Submit a scene" }));
  const engines = (await call(() => api.listEngines())).engines;
  const examples = (await call(() => api.listExamples())).examples;
  const scene = { engine: params.get("engine") || engines[0].name };
  const top = h("div", { class: "row" });
  const engSel = h("select", { id: "engine" }, engines.map((e) => h("option", { value: e.name, text: `${e.name} — ${e.title}` })));
  const exSel = h("select", { id: "example" });
  const jsonBtn = h("button", { type: "button", id: "edit-json", "aria-pressed": "false", text: "Edit as JSON" });
  top.append(h("label", { for: "engine", text: "Engine" }), engSel, h("label", { for: "example", text: "Start from example" }), exSel, jsonBtn);
  const form = h("form", { id: "scene-form", novalidate: true, "aria-label": "Scene" });
  const fields = h("div", { id: "fields" });
  const json = h("textarea", { id: "scene-json", "aria-label": "Scene as JSON", hidden: true, spellcheck: "false" });
  const topErr = h("div", { id: "form-errors", role: "alert" });
  const submit = h("button", { type: "submit", id: "submit", text: "Submit job" });
  form.append(topErr, fields, json, h("div", { class: "row" }, submit));
  main.append(top, form);
  let jsonMode = false;
  let info = null, eschema = null, sceneSchema = null;

  function fillExamples() {
    exSel.replaceChildren(h("option", { value: "", text: "(engine defaults)" }),
      ...examples.filter((x) => x.engine === scene.engine).map((x) => h("option", { value: x.name, text: x.label })));
  }
  async function loadEngine(name, base) {
    info = await call(() => api.getEngine(name));
    eschema = await schemaOf(info.schema);
    sceneSchema = await schemaOf("scene.schema.json");
    for (const k of Object.keys(scene)) delete scene[k];
    Object.assign(scene, base || { engine: name, ...structuredClone(info.defaults || {}) });
    scene.engine = name;
    engSel.value = name;
    fillExamples();
    buildFields();
  }
  function fieldFor(ptr, s, name) {
    const id = nextId("f");
    const wrap = h("div", { class: "field", "data-pointer": ptr });
    const helpId = id + "-help", errId = id + "-err";
    let input;
    const cur = getAt(scene, ptr);
    if (s.enum) {
      input = h("select", { id, name: ptr }, h("option", { value: "", text: s.default !== undefined ? `(default ${s.default})` : "(none)" }),
        s.enum.map((v) => h("option", { value: String(v), text: String(v), selected: cur === v })));
    } else if (s.type === "boolean") {
      input = h("input", { id, name: ptr, type: "checkbox", checked: cur === true });
    } else {
      const num = s.type === "number" || s.type === "integer";
      input = h("input", { id, name: ptr, type: num ? "number" : "text", step: s.type === "integer" ? "1" : "any",
        min: s.minimum, max: s.maximum, placeholder: s.default !== undefined ? `default ${s.default}` : "", value: cur ?? "" });
    }
    input.setAttribute("aria-describedby", `${helpId} ${errId}`);
    const err = h("div", { class: "err", id: errId, "aria-live": "polite" });
    const read = () => {
      if (s.type === "boolean") return input.checked ? true : undefined;
      const raw = input.value.trim();
      if (raw === "") return undefined;
      if (s.enum) { const hit = s.enum.find((v) => String(v) === raw); return hit === undefined ? raw : hit; }
      if (s.type === "number" || s.type === "integer") return Number(raw);
      return raw;
    };
    const validate = () => {
      const msg = checkValue(s, read());
      err.textContent = msg ? `${ptr}: ${msg}` : "";
      wrap.classList.toggle("invalid", !!msg);
      input.setAttribute("aria-invalid", msg ? "true" : "false");
      return !msg;
    };
    input.addEventListener("change", () => { setAt(scene, ptr, read()); validate(); });
    wrap.validate = validate;
    wrap.append(h("label", { for: id, text: name }), input,
      h("div", { class: "help", id: helpId, text: (s.description || "") }), err);
    return wrap;
  }
  function buildFields() {
    fields.replaceChildren();
    const props = eschema.properties || {};
    const general = h("fieldset", {}, h("legend", { text: "Run" }));
    general.append(fieldFor("/label", sceneSchema.properties.label, "label"), fieldFor("/seed", sceneSchema.properties.seed, "seed"));
    fields.append(general);
    for (const [k, s0] of Object.entries(props)) {
      if (s0 === true || k === "engine") continue;
      const [s, ctx] = deref(s0, info.schema);
      if (!s) continue;
      if (s.type === "object" && s.properties) {
        const fs = h("fieldset", {}, h("legend", { text: k }));
        if (s.description) fs.append(h("p", { class: "help", text: s.description }));
        let n = 0;
        for (const [k2, s1] of Object.entries(s.properties)) {
          const [s2] = deref(s1, ctx);
          if (simple(s2)) { fs.append(fieldFor(`/${k}/${k2}`, s2, k2)); n++; }
        }
        if (n) fields.append(fs);
      } else if (s.type === "array" && s.items && s.items.enum) {
        const fs = h("fieldset", { "data-pointer": `/${k}`, class: "field" }, h("legend", { text: k }));
        const cur = getAt(scene, `/${k}`) || s.default || [];
        for (const v of s.items.enum) {
          const id = nextId("c");
          const cb = h("input", { type: "checkbox", id, value: v, checked: cur.includes(v) });
          cb.addEventListener("change", () => {
            const sel = [...fs.querySelectorAll("input:checked")].map((x) => x.value);
            setAt(scene, `/${k}`, sel);
          });
          fs.append(h("span", {}, cb, h("label", { for: id, text: ` ${v} ` })));
        }
        fs.append(h("div", { class: "err" }));
        fields.append(fs);
      } else if (simple(s)) {
        fields.append(fieldFor(`/${k}`, s, k));
      }
    }
    // the generic sweep driver
    const sw = h("fieldset", {}, h("legend", { text: "sweep (optional)" }));
    const [spar0] = deref({ $ref: "#/$defs/sweep_parameter" }, "scene.schema.json");
    const spar = simple(spar0) ? spar0 : { type: "string", description: "Parameter to sweep by JSON path, e.g. fill.level" };
    sw.append(fieldFor("/sweep/parameter", spar, "parameter"),
      fieldFor("/sweep/from", { type: "number", description: "first value" }, "from"),
      fieldFor("/sweep/to", { type: "number", description: "last value" }, "to"),
      fieldFor("/sweep/step", { type: "number", exclusiveMinimum: 0, description: "step between values" }, "step"));
    fields.append(sw);
  }
  function clearServerErrors() {
    topErr.replaceChildren();
    for (const f of form.querySelectorAll(".field")) {
      const e = f.querySelector(".err");
      if (e && e.dataset.server) { e.textContent = ""; delete e.dataset.server; f.classList.remove("invalid"); }
    }
  }
  function showServerErrors(problem) {
    const errs = problem.errors && problem.errors.length ? problem.errors : [{ pointer: "", detail: problem.detail || problem.title }];
    let first = null;
    for (const { pointer, detail } of errs) {
      // the field of that pointer, or its nearest ancestor shown in the form
      let p = pointer || "", f = null;
      while (!f && p) { f = form.querySelector(`.field[data-pointer="${CSS.escape(p)}"]`); if (!f) p = p.replace(/\/[^/]*$/, ""); }
      if (f && !jsonMode) {
        const e = f.querySelector(".err");
        e.textContent = `${pointer}: ${detail}`;
        e.dataset.server = "1";
        f.classList.add("invalid");
        first = first || f;
      } else {
        topErr.append(h("p", { class: "errbox", text: `${pointer || "scene"}: ${detail}` }));
      }
    }
    (first || topErr).scrollIntoView({ block: "center" });
    const inp = first && first.querySelector("input, select");
    if (inp) inp.focus();
  }
  engSel.addEventListener("change", () => loadEngine(engSel.value));
  exSel.addEventListener("change", async () => {
    if (!exSel.value) return loadEngine(scene.engine);
    const ex = await call(() => api.getExample(exSel.value));
    const pick = exSel.value;
    await loadEngine(ex.engine, ex);
    exSel.value = pick;
  });
  jsonBtn.addEventListener("click", () => {
    if (!jsonMode) {
      json.value = JSON.stringify(scene, null, 2);
    } else {
      try {
        const s = JSON.parse(json.value);
        for (const k of Object.keys(scene)) delete scene[k];
        Object.assign(scene, s);
        buildFields();
      } catch (e) { topErr.replaceChildren(h("p", { class: "errbox", text: `JSON: ${e.message}` })); return; }
    }
    jsonMode = !jsonMode;
    json.hidden = !jsonMode;
    fields.hidden = jsonMode;
    jsonBtn.setAttribute("aria-pressed", String(jsonMode));
    jsonBtn.textContent = jsonMode ? "Back to the form" : "Edit as JSON";
  });
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    clearServerErrors();
    let body = scene;
    if (jsonMode) {
      try { body = JSON.parse(json.value); } catch (e) { topErr.replaceChildren(h("p", { class: "errbox", text: `JSON: ${e.message}` })); return; }
    } else {
      const bad = [...fields.querySelectorAll(".field")].filter((f) => f.validate && !f.validate());
      if (bad.length) { bad[0].querySelector("input, select").focus(); return; }
    }
    submit.disabled = true;
    try {
      const job = await call(() => api.submitJob(body));
      history.pushState(null, "", `/ui/jobs/${job.id}`);
      route();
    } catch (e) {
      if (e instanceof ApiError && e.problem && e.problem.status) showServerErrors(e.problem);
      else showError(topErr, e);
    } finally { submit.disabled = false; }
  });
  const exName = params.get("example");
  if (exName) {
    const ex = await call(() => api.getExample(exName));
    await loadEngine(ex.engine, ex);
    exSel.value = exName;
  } else await loadEngine(scene.engine);
}

// ---- one job: watch and look --------------------------------------------------------------------
async function viewJob(id) {
  const info = await call(() => api.getJob(id));
  const title = h("h2", { text: info.label || `Job ${id}` });
  const status = h("span", { class: "status", id: "job-status", text: info.status });
  const bar = h("progress", { id: "job-progress", max: "100", value: String(info.progress || 0), "aria-label": "Progress" });
  const pct = h("span", { id: "job-percent", text: `${fmt(info.progress || 0)} %` });
  const cancel = h("button", { type: "button", id: "cancel", text: "Cancel job" });
  const log = h("ol", { id: "events", "aria-label": "Events", "aria-live": "off" });
  const look = h("section", { id: "look", "aria-label": "Results" });
  main.append(title, h("p", {}, `Job ${id} · ${info.engine} · `, status),
    h("div", { class: "row" }, bar, pct, cancel),
    h("details", { open: true, id: "events-box" }, h("summary", { text: "Live events" }), log), look);
  let done = false;
  cancel.addEventListener("click", async () => {
    cancel.disabled = true;
    try { await call(() => api.dismissJob(id)); } catch (e) { showError(look, e); }
  });
  const finish = async (state) => {
    if (done) return;
    done = true;
    cancel.disabled = true;
    status.textContent = state;
    document.getElementById("events-box").open = false;
    if (state === "successful") await renderResults(id, look);
    else if (state === "failed") {
      const j = await call(() => api.getJob(id));
      look.append(h("p", { class: "errbox", text: `Failed: ${j.message || "no reason recorded"}` }));
    }
  };
  if (["successful", "failed", "dismissed"].includes(info.status)) { bar.value = info.status === "successful" ? 100 : bar.value; return finish(info.status); }
  // The server closes a stream it could not keep up with (or on restart):
  // subscribe again; the first event of a new stream is the current status.
  for (let attempt = 0; !done && attempt < 20; attempt++) {
    if (attempt) await new Promise((r) => setTimeout(r, 1000));
    try {
      for await (const ev of api.jobEvents(id)) {
        log.append(h("li", { class: `ev ev-${ev.event}`, text: `${ev.event} ${JSON.stringify(ev.data)}` }));
        log.scrollTop = log.scrollHeight;
        const d = ev.data || {};
        if (typeof d.progress === "number") { bar.value = d.progress; pct.textContent = `${fmt(d.progress)} %`; }
        if (ev.event === "status") {
          status.textContent = d.status;
          if (["successful", "failed", "dismissed"].includes(d.status)) { await finish(d.status); break; }
        }
      }
    } catch (e) { if (!done && !(e instanceof TypeError)) { showError(look, e); break; } }
  }
  if (!done) { const j = await call(() => api.getJob(id)); if (["successful", "failed", "dismissed"].includes(j.status)) await finish(j.status); }
}

function summaryRows(summary, prefix = "") {
  const rows = [];
  for (const [k, v] of Object.entries(summary || {})) {
    if (v !== null && typeof v === "object" && !Array.isArray(v)) rows.push(...summaryRows(v, `${prefix}${k}.`));
    else if (!Array.isArray(v)) rows.push([prefix + k, v]);
  }
  return rows;
}

async function plotInto(el, id, name, compare) {
  const svg = await call(() => api.getPlot(id, name, { compare }));
  el.innerHTML = svg.replace(/^<\?xml[^>]*>\s*/, "");
}

function plotNames(res) {
  const names = Object.keys(res.series || {}).filter((n) => !n.endsWith("_model"));
  if (res.sweep) names.unshift("sweep");
  return names;
}

async function renderResults(id, look) {
  const res = await call(() => api.getResults(id));
  const names = plotNames(res);
  if (res.sweep) {
    const sw = res.sweep;
    look.append(h("p", { id: "sweep-line" }, `Sweep of ${sw.parameter}: optimum ${fmt(sw.optimum && sw.optimum.value)} ` +
      `(${sw.metric || "efficiency"} ${fmt(sw.optimum && sw.optimum[sw.metric || "efficiency"])}), core onset ${fmt(sw.core_onset)}`));
  }
  if (names.length) {
    look.append(h("h3", { text: "Plots" }));
    const grid = h("div", { class: "plots" });
    look.append(grid);
    for (const n of names) {
      const fig = h("figure", { class: "plot", "data-series": n });
      const box = h("div");
      fig.append(box, h("figcaption", {}, `${n} · `, h("a", { href: api.url(`/jobs/${id}/plots/${n}.svg`), text: "SVG" }), " · ",
        h("a", { href: api.url(`/jobs/${id}/plots/${n}.png`), text: "PNG" }),
        n !== "sweep" ? [" · ", h("a", { href: api.url(`/jobs/${id}/series/${n}`, { format: "csv" }), text: "CSV" })] : []));
      grid.append(fig);
      await plotInto(box, id, n);
    }
  }
  const snaps = (res.artifacts || []).filter((a) => a.type === "image/png")
    .map((a) => ({ ...a, rev: Number((a.name.match(/rev([0-9.]+)\.png$/) || [])[1]) }))
    .sort((a, b) => a.rev - b.rev);
  if (snaps.length) {
    look.append(h("h3", { text: "Snapshots" }));
    const img = h("img", { id: "snapshot", alt: "" });
    const cap = h("figcaption", { id: "snapshot-caption" });
    const slider = h("input", { type: "range", id: "rev-slider", min: "0", max: String(snaps.length - 1), step: "1", value: "0" });
    const show = async () => {
      const a = snaps[Number(slider.value)];
      const blob = await call(() => api.getArtifact(id, a.name));
      if (img.src) URL.revokeObjectURL(img.src);
      img.src = URL.createObjectURL(blob);
      img.alt = `snapshot at revolution ${a.rev}`;
      cap.textContent = `revolution ${fmt(a.rev)} (${a.name})`;
      slider.setAttribute("aria-valuetext", `revolution ${a.rev}`);
    };
    slider.addEventListener("input", show);
    look.append(h("div", { class: "row" }, h("label", { for: "rev-slider", text: "Revolution" }), slider),
      h("figure", { class: "snap" }, img, cap));
    await show();
  }
  const sumT = h("table", { id: "summary" }, h("tr", {}, h("th", { scope: "col", text: "metric" }), h("th", { scope: "col", text: "value" })));
  for (const [k, v] of summaryRows({ fill: res.fill, ...res.summary, cost: res.cost, error: res.error })) sumT.append(h("tr", {}, h("th", { scope: "row", text: k }), h("td", { class: "num", text: fmt(v) })));
  look.append(h("details", { open: !res.sweep }, h("summary", { text: "Summary" }), h("div", { class: "scroll" }, sumT)));
  if (res.sweep) {
    const sw = res.sweep, m = sw.metric || "efficiency";
    const t = h("table", { id: "sweep-table" }, h("tr", {}, h("th", { text: sw.parameter }), h("th", { text: m }), h("th", { text: "status" })));
    for (const p of sw.points) t.append(h("tr", {}, h("td", { class: "num", text: fmt(p.value) }), h("td", { class: "num", text: fmt(p.summary ? p.summary[m] : null) }), h("td", { text: p.status })));
    look.append(h("details", {}, h("summary", { text: `Sweep points (${sw.points.length})` }), h("div", { class: "scroll" }, t)));
  }
  const others = (res.artifacts || []).filter((a) => a.type !== "image/png");
  if (others.length) look.append(h("h3", { text: "Other artifacts" }), h("ul", {}, others.map((a) => h("li", {}, a.name))));
  look.append(h("p", {}, h("a", { href: api.url(`/jobs/${id}/results`), text: "result JSON" }), " · ",
    h("a", { href: `/ui/compare?ids=${encodeURIComponent(id)}`, text: "compare with…" })));
}

// ---- job list ---------------------------------------------------------------------------------------
const LIST_KEYS = ["state", "engine", "shape", "label", "fill_min", "fill_max", "efficiency_min", "efficiency_max", "sort", "limit", "cursor"];
async function viewJobs() {
  main.append(h("h2", { text: "Jobs" }));
  const q = {};
  for (const k of LIST_KEYS) if (params.get(k)) q[k] = params.get(k);
  const form = h("form", { id: "filters", "aria-label": "Filters" });
  const mk = (k, label, attrs = {}) => {
    const id = `flt-${k}`;
    return h("span", { class: "field-inline" }, h("label", { for: id, text: label }), " ",
      h("input", { id, name: k, value: q[k] || "", size: 10, ...attrs }), " ");
  };
  const state = h("select", { id: "flt-state", name: "state" }, ["", "accepted", "running", "successful", "failed", "dismissed"].map((s) =>
    h("option", { value: s, text: s || "(any)", selected: (q.state || "") === s })));
  form.append(h("div", { class: "row" }, h("label", { for: "flt-state", text: "state" }), state,
    mk("engine", "engine"), mk("shape", "shape"), mk("label", "label"),
    mk("fill_min", "fill ≥", { type: "number", step: "any" }), mk("fill_max", "fill ≤", { type: "number", step: "any" }),
    mk("efficiency_min", "efficiency ≥", { type: "number", step: "any" }),
    mk("parent", "parent", { placeholder: "none" }),
    mk("sort", "sort", { placeholder: "-created" }), mk("limit", "per page", { type: "number", min: "1", max: "1000" }),
    h("button", { type: "submit", text: "Apply" })));
  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    const u = new URLSearchParams();
    for (const el of form.elements) if (el.name && el.value) u.set(el.name, el.value);
    history.pushState(null, "", `/ui/jobs${u.toString() ? "?" + u : ""}`);
    route();
  });
  main.append(form);
  // Top-level jobs unless the URL asks for a parent's children (a sweep's
  // points and a study's runs are jobs too, listed under their parent).
  const list = await call(() => api.listJobs({ parent: "none", ...q }));
  const t = h("table", { id: "job-list" }, h("tr", {}, ["", "job", "label", "engine", "status", "efficiency", "created"].map((c) => h("th", { scope: "col", text: c }))));
  for (const j of list.jobs) {
    const cb = h("input", { type: "checkbox", class: "pick", value: j.id, "aria-label": `select ${j.id} for comparison` });
    t.append(h("tr", { "data-id": j.id }, h("td", {}, cb), h("td", {}, h("a", { href: `/ui/jobs/${j.id}`, text: j.id })),
      h("td", { text: j.label || "" }), h("td", { text: j.engine }), h("td", { text: j.status }),
      h("td", { class: "num", text: j.summary && j.summary.efficiency !== undefined ? fmt(j.summary.efficiency) : "" }),
      h("td", { text: j.created })));
  }
  const cmp = h("button", { type: "button", id: "compare-selected", text: "Compare selected" });
  cmp.addEventListener("click", () => {
    const ids = [...t.querySelectorAll("input.pick:checked")].map((x) => x.value);
    if (ids.length < 2) return alert("Select two or more jobs");
    history.pushState(null, "", `/ui/compare?ids=${ids.map(encodeURIComponent).join(",")}`);
    route();
  });
  const nav = h("div", { class: "row" }, h("span", { id: "job-count", text: `${list.jobs.length} job(s) on this page` }), cmp);
  if (list.next) {
    // `next` is the API link of the next page (/jobs?...&cursor=...): the
    // same query makes the page's own link, so it can be shared.
    const i = list.next.indexOf("?");
    const u = new URLSearchParams(i >= 0 ? list.next.slice(i + 1) : `cursor=${list.next}`);
    nav.append(h("a", { id: "next-page", href: `/ui/jobs?${u}`, text: "Next page →" }));
  }
  if (q.cursor) { const u = new URLSearchParams(location.search); u.delete("cursor"); nav.append(h("a", { href: `/ui/jobs?${u}`, text: "First page" })); }
  main.append(h("div", { class: "scroll" }, t), nav);
}

// ---- compare ----------------------------------------------------------------------------------------------
async function viewCompare() {
  const ids = (params.get("ids") || "").split(",").filter(Boolean);
  main.append(h("h2", { text: "Compare jobs" }));
  const form = h("form", { class: "row" }, h("label", { for: "cmp-ids", text: "Job ids (comma separated)" }),
    h("input", { id: "cmp-ids", name: "ids", type: "text", value: ids.join(","), size: 50 }), h("button", { type: "submit", text: "Compare" }));
  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    history.pushState(null, "", `/ui/compare?ids=${encodeURIComponent(form.elements.ids.value.replace(/\s+/g, ""))}`.replace(/%2C/g, ","));
    route();
  });
  main.append(form);
  if (ids.length < 1) return;
  const results = await Promise.all(ids.map((id) => call(() => api.getResults(id))));
  const rows = {};
  results.forEach((r, i) => { for (const [k, v] of summaryRows({ fill: r.fill, ...r.summary, optimum: r.sweep && r.sweep.optimum })) (rows[k] = rows[k] || [])[i] = v; });
  const t = h("table", { id: "compare-table" }, h("tr", {}, h("th", { text: "metric" }), results.map((r, i) => h("th", { scope: "col" }, h("a", { href: `/ui/jobs/${ids[i]}`, text: r.label || ids[i] })))));
  for (const [k, vs] of Object.entries(rows)) t.append(h("tr", {}, h("th", { scope: "row", text: k }), ids.map((_, i) => h("td", { class: "num", text: fmt(vs[i] ?? null) }))));
  main.append(h("div", { class: "scroll" }, t));
  // plots every job has, overlaid (server-drawn with compare=)
  const common = plotNames(results[0]).filter((n) => results.every((r) => plotNames(r).includes(n)));
  const grid = h("div", { class: "plots" });
  main.append(h("h3", { text: "Overlaid plots" }), grid);
  for (const n of common) {
    const box = h("div");
    grid.append(h("figure", { class: "plot", "data-series": n }, box, h("figcaption", { text: n })));
    await plotInto(box, ids[0], n, ids.slice(1));
  }
}

route();
