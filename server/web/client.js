// Tumbler API client: one method per operation of schema/openapi.yaml (the
// operationId is the method name). Works in a browser and in Node 18+ (fetch).
// Errors are thrown as ApiError carrying the problem+json document.
//
//   import { Tumbler } from "http://127.0.0.1:8080/client.js";
//   const api = new Tumbler({ base: "http://127.0.0.1:8080", token });
//   const job = await api.submitJob(scene);
//   for await (const ev of api.jobEvents(job.id)) console.log(ev.event, ev.data);

export class ApiError extends Error {
  constructor(status, problem) {
    super((problem && (problem.detail || problem.title)) || `HTTP ${status}`);
    this.status = status;
    this.problem = problem || {};
    // [{pointer, detail}] for a 422
    this.errors = (problem && problem.errors) || [];
  }
}

export class Tumbler {
  // base: the daemon's origin ("" = same origin); token: bearer token or null.
  constructor({ base = "", token = null } = {}) {
    this.base = base.replace(/\/$/, "");
    this.token = token;
  }

  headers(extra = {}) {
    const h = { ...extra };
    if (this.token) h.Authorization = `Bearer ${this.token}`;
    return h;
  }

  url(path, query) {
    let u = this.base + path;
    if (query) {
      const q = new URLSearchParams();
      for (const [k, v] of Object.entries(query))
        if (v !== undefined && v !== null && v !== "") q.append(k, String(v));
      const s = q.toString();
      if (s) u += "?" + s;
    }
    return u;
  }

  async request(method, path, { query, body, accept = "application/json", headers = {}, as = "json", signal } = {}) {
    const h = this.headers({ Accept: accept, ...headers });
    if (body !== undefined) h["Content-Type"] = "application/json";
    const r = await fetch(this.url(path, query), {
      method,
      headers: h,
      body: body === undefined ? undefined : typeof body === "string" ? body : JSON.stringify(body),
      signal,
    });
    if (!r.ok) {
      let problem = null;
      try { problem = await r.json(); } catch { /* not JSON */ }
      throw new ApiError(r.status, problem);
    }
    if (as === "response") return r;
    if (as === "text") return r.text();
    if (as === "blob") return r.blob();
    return r.status === 204 ? null : r.json();
  }

  // ---- discovery
  getLanding() { return this.request("GET", "/"); }
  listEngines() { return this.request("GET", "/engines"); }
  getEngine(name) { return this.request("GET", `/engines/${encodeURIComponent(name)}`); }
  // path: "scene.schema.json" or "engines/geometric.schema.json"
  getSchema(path) { return this.request("GET", `/schema/${path}`); }
  getEngineSchema(file) { return this.getSchema(`engines/${file}`); }
  listExamples() { return this.request("GET", "/examples"); }
  getExample(name) { return this.request("GET", `/examples/${encodeURIComponent(name)}`); }
  getHealth() { return this.request("GET", "/health"); }
  getMetrics() { return this.request("GET", "/metrics", { accept: "text/plain", as: "text" }); }

  // ---- jobs
  // scene: object or JSON text. Returns the status info (201).
  submitJob(scene, { idempotencyKey } = {}) {
    const headers = idempotencyKey ? { "Idempotency-Key": idempotencyKey } : {};
    return this.request("POST", "/jobs", { body: scene, headers });
  }
  // query: {state, engine, shape, fill_min, ..., sort, limit, cursor}
  listJobs(query = {}) { return this.request("GET", "/jobs", { query }); }
  getJob(id) { return this.request("GET", `/jobs/${encodeURIComponent(id)}`); }
  dismissJob(id) { return this.request("DELETE", `/jobs/${encodeURIComponent(id)}`); }
  getResults(id) { return this.request("GET", `/jobs/${encodeURIComponent(id)}/results`); }
  getSeries(id, name, { format } = {}) {
    const csv = format === "csv";
    return this.request("GET", `/jobs/${encodeURIComponent(id)}/series/${encodeURIComponent(name)}`,
      { query: csv ? { format: "csv" } : undefined, accept: csv ? "text/csv" : "application/json", as: csv ? "text" : "json" });
  }
  getArtifact(id, name) {
    return this.request("GET", `/jobs/${encodeURIComponent(id)}/artifacts/${encodeURIComponent(name)}`,
      { accept: "*/*", as: "blob" });
  }
  // The server-drawn plot as SVG text (format "png" gives a Blob).
  getPlot(id, series, { format = "svg", width, height, compare } = {}) {
    const query = { width, height, compare: Array.isArray(compare) ? compare.join(",") : compare };
    return this.request("GET", `/jobs/${encodeURIComponent(id)}/plots/${encodeURIComponent(series)}.${format}`,
      { query, accept: format === "png" ? "image/png" : "image/svg+xml", as: format === "png" ? "blob" : "text" });
  }

  // Server-Sent Events of a job (GET /jobs/{id}/events), read with fetch so
  // that the bearer token can be sent (EventSource cannot send headers).
  // Yields {event, id, data} with data parsed as JSON; ends with the stream
  // (after the terminal status). Stop early with an AbortSignal.
  getJobEvents(id, opts) { return this.jobEvents(id, opts); }
  async *jobEvents(id, { signal } = {}) {
    const r = await this.request("GET", `/jobs/${encodeURIComponent(id)}/events`,
      { accept: "text/event-stream", as: "response", signal });
    const reader = r.body.getReader();
    const dec = new TextDecoder();
    let buf = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buf += dec.decode(value, { stream: true });
      let cut;
      while ((cut = buf.indexOf("\n\n")) >= 0) {
        const block = buf.slice(0, cut);
        buf = buf.slice(cut + 2);
        const ev = { event: "message", id: null, data: "" };
        let has = false;
        for (const line of block.split("\n")) {
          if (!line || line.startsWith(":")) continue;
          const i = line.indexOf(":");
          const k = i < 0 ? line : line.slice(0, i);
          const v = i < 0 ? "" : line.slice(i + 1).replace(/^ /, "");
          if (k === "event") ev.event = v;
          else if (k === "id") ev.id = v;
          else if (k === "data") { ev.data += (ev.data ? "\n" : "") + v; has = true; }
        }
        if (!has) continue;
        try { ev.data = JSON.parse(ev.data); } catch { /* keep text */ }
        yield ev;
      }
    }
  }
}
