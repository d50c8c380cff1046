// Schema checks with real validators from the npm registry:
//  1. schema/openapi.yaml is valid OpenAPI 3.1 (@seriousme/openapi-schema-validator,
//     strict JSON Schema of the OAS 3.1 spec) and dereferences cleanly
//     (@apidevtools/swagger-parser), and it describes every route of the contract;
//  2. schema/*.schema.json (and schema/engines/*.json) compile with Ajv in
//     JSON Schema 2020-12 mode with formats;
//  3. every schema/examples/*.json validates against scene.schema.json, every
//     schema/examples/results/*.json against result.schema.json, every
//     schema/examples/invalid/*.json is rejected, and a few scenes that any
//     correct scene schema must refuse are refused.
// Usage: node check.mjs [SCHEMA_DIR]   (default: ../../schema next to this file)
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import * as yaml from "js-yaml";
import Ajv2020 from "ajv/dist/2020.js";
import addFormats from "ajv-formats";
import { Validator } from "@seriousme/openapi-schema-validator";
import SwaggerParser from "@apidevtools/swagger-parser";

const here = path.dirname(fileURLToPath(import.meta.url));
const schemaDir = path.resolve(process.argv[2] || path.join(here, "..", "..", "schema"));
let passed = 0;
let failed = 0;

function ok(cond, what, detail) {
  if (cond) {
    passed++;
  } else {
    failed++;
    console.log(`FAIL ${what}${detail ? `\n     ${detail}` : ""}`);
  }
  return cond;
}

function readJson(file) {
  try {
    return JSON.parse(fs.readFileSync(file, "utf8"));
  } catch (e) {
    ok(false, `${path.relative(schemaDir, file)} parses as JSON`, e.message);
    return undefined;
  }
}

function listJson(dir) {
  if (!fs.existsSync(dir)) return [];
  return fs
    .readdirSync(dir)
    .filter((f) => f.endsWith(".json"))
    .sort()
    .map((f) => path.join(dir, f));
}

function fmtErrors(errors) {
  return (errors || [])
    .slice(0, 8)
    .map((e) => `${e.instancePath || "/"} ${e.message}${e.params ? " " + JSON.stringify(e.params) : ""}`)
    .join("\n     ");
}

// ---- 1. OpenAPI ---------------------------------------------------------------

// The routes of the daemon contract; each must be described with these methods.
const ROUTES = {
  "/": ["get"],
  "/engines": ["get"],
  "/engines/{name}": ["get"],
  "/jobs": ["get", "post"],
  "/jobs/{id}": ["get", "delete"],
  "/jobs/{id}/results": ["get"],
  "/jobs/{id}/series/{name}": ["get"],
  "/jobs/{id}/artifacts/{name}": ["get"],
  "/health": ["get"],
  "/metrics": ["get"],
};
// Query parameters of GET /jobs that the contract names.
const LIST_PARAMS = ["state", "engine", "shape", "fill_min", "fill_max", "created_after",
  "created_before", "label", "sort", "limit", "cursor"];

async function checkOpenApi() {
  const file = path.join(schemaDir, "openapi.yaml");
  if (!ok(fs.existsSync(file), "schema/openapi.yaml exists", `not found: ${file}`)) return;
  let doc;
  try {
    doc = yaml.load(fs.readFileSync(file, "utf8"));
  } catch (e) {
    ok(false, "openapi.yaml parses as YAML", e.message);
    return;
  }
  ok(/^3\.[01]\.\d+$/.test(String(doc.openapi)), "openapi version is 3.0.x or 3.1.x", `got ${doc.openapi}`);

  const validator = new Validator();
  const res = await validator.validate(structuredClone(doc));
  ok(res.valid, `openapi.yaml is valid OpenAPI ${validator.version}`,
    JSON.stringify(res.errors, null, 1)?.slice(0, 2000));

  try {
    const api = await SwaggerParser.validate(structuredClone(doc));
    ok(api && api.paths, "swagger-parser validates and dereferences openapi.yaml");
  } catch (e) {
    ok(false, "swagger-parser validates and dereferences openapi.yaml", e.message.slice(0, 2000));
  }

  const ids = new Set();
  for (const [route, methods] of Object.entries(ROUTES)) {
    const item = doc.paths?.[route];
    if (!ok(item, `openapi describes ${route}`)) continue;
    for (const m of methods) {
      const op = item[m];
      if (!ok(op, `openapi describes ${m.toUpperCase()} ${route}`)) continue;
      ok(op.operationId && !ids.has(op.operationId), `${m.toUpperCase()} ${route} has a unique operationId`);
      ids.add(op.operationId);
      const codes = Object.keys(op.responses || {});
      ok(codes.some((c) => /^2/.test(c)), `${m.toUpperCase()} ${route} documents a 2xx response`);
      // Every documented 4xx/5xx is problem+json (RFC 9457).
      for (const c of codes.filter((c) => /^[45]/.test(c))) {
        let r = op.responses[c];
        if (r.$ref) r = resolveRef(doc, r.$ref);
        ok(r?.content?.["application/problem+json"],
          `${m.toUpperCase()} ${route} ${c} is application/problem+json`);
      }
    }
  }
  const post = doc.paths?.["/jobs"]?.post;
  if (post) {
    const codes = Object.keys(post.responses || {});
    for (const c of ["201", "400", "413", "415", "422"])
      ok(codes.includes(c), `POST /jobs documents ${c}`);
    ok(codes.includes("429") || codes.includes("503"), "POST /jobs documents 429 or 503 (queue full)");
    const names = (post.parameters || []).map((p) => (p.$ref ? resolveRef(doc, p.$ref) : p).name);
    ok(names.includes("Idempotency-Key"), "POST /jobs documents the Idempotency-Key header");
  }
  const list = doc.paths?.["/jobs"]?.get;
  if (list) {
    const names = (list.parameters || []).map((p) => (p.$ref ? resolveRef(doc, p.$ref) : p).name);
    for (const p of LIST_PARAMS) ok(names.includes(p), `GET /jobs documents the '${p}' parameter`);
  }
  // Every component schema compiles as strict JSON Schema 2020-12 (the
  // dialect of OAS 3.1): a YAML slip such as an unquoted comma in a flow
  // mapping turns into an unknown keyword here.
  if (String(doc.openapi).startsWith("3.1")) {
    const a = newAjv();
    const fix = (s) => JSON.parse(JSON.stringify(s).replace(/"#\/components\/schemas\//g, '"urn:tumbler:openapi#/$defs/'));
    try {
      a.addSchema({ $id: "urn:tumbler:openapi", $defs: fix(doc.components?.schemas || {}) });
      for (const name of Object.keys(doc.components?.schemas || {})) {
        try {
          a.compile({ $ref: `urn:tumbler:openapi#/$defs/${name}` });
          ok(true, `components.schemas.${name} compiles`);
        } catch (e) {
          ok(false, `components.schemas.${name} compiles (strict 2020-12)`, e.message);
        }
      }
    } catch (e) {
      ok(false, "components.schemas compile (strict 2020-12)", e.message);
    }
  }
  ok(doc.components?.securitySchemes &&
    Object.values(doc.components.securitySchemes).some((s) => s.type === "http" && /bearer/i.test(s.scheme)),
  "openapi declares a bearer security scheme");
  return doc;
}

function resolveRef(doc, ref) {
  if (!ref.startsWith("#/")) return undefined;
  return ref.slice(2).split("/").reduce((o, k) => o?.[k.replace(/~1/g, "/").replace(/~0/g, "~")], doc);
}

// ---- 2./3. JSON Schemas and examples ------------------------------------------

function newAjv() {
  // strictSchema catches unknown keywords (a misspelt "minimun" would silently
  // validate nothing); strictRequired / strictTypes are off because
  // `required` inside if/then and type-per-branch are valid 2020-12 idioms.
  const ajv = new Ajv2020({
    strictSchema: true, strictNumbers: true, strictRequired: false, strictTypes: false,
    strictTuples: false, allErrors: true, allowUnionTypes: true,
  });
  addFormats(ajv);
  return ajv;
}

function checkSchemas(openapi) {
  const ajv = newAjv();
  const files = [...listJson(schemaDir).filter((f) => f.endsWith(".schema.json")),
    ...listJson(path.join(schemaDir, "engines"))];
  const byName = {};
  // A schema without $id is registered at its path relative to the base of
  // scene.schema.json's $id, so relative $refs between the files resolve.
  let base = `file://${schemaDir}/`;
  try {
    const sc = JSON.parse(fs.readFileSync(path.join(schemaDir, "scene.schema.json"), "utf8"));
    if (sc.$id) base = new URL(".", sc.$id).href;
  } catch {
    /* reported below */
  }
  // Add all first (cross references by $id), then compile each.
  for (const f of files) {
    const s = readJson(f);
    if (s === undefined) continue;
    const rel = path.relative(schemaDir, f);
    const key = s.$id || new URL(rel, base).href;
    try {
      ajv.addSchema(s, s.$id ? undefined : key);
      byName[rel] = key;
    } catch (e) {
      ok(false, `${rel} can be added to Ajv`, e.message);
    }
  }
  for (const [rel, key] of Object.entries(byName)) {
    try {
      ok(ajv.getSchema(key), `${rel} compiles (JSON Schema 2020-12, strict schema)`);
    } catch (e) {
      ok(false, `${rel} compiles (JSON Schema 2020-12, strict schema)`, e.message);
      delete byName[rel];
    }
  }

  const scene = byName["scene.schema.json"] ? ajv.getSchema(byName["scene.schema.json"]) : null;
  ok(scene, "schema/scene.schema.json exists and compiles",
    `missing or broken: ${path.join(schemaDir, "scene.schema.json")}`);
  const examples = listJson(path.join(schemaDir, "examples"));
  ok(examples.length > 0, "schema/examples/ has at least one scene", `no *.json in ${path.join(schemaDir, "examples")}`);
  if (scene) {
    for (const f of examples) {
      const ex = readJson(f);
      if (ex === undefined) continue;
      ok(scene(ex), `examples/${path.basename(f)} is a valid scene`, fmtErrors(scene.errors));
    }
    for (const f of listJson(path.join(schemaDir, "examples", "invalid"))) {
      const ex = readJson(f);
      if (ex === undefined) continue;
      ok(!scene(ex), `examples/invalid/${path.basename(f)} is rejected by scene.schema.json`);
    }
    // Scenes every correct scene schema refuses (not an empty schema).
    const refuse = {
      "engine is a number": { engine: 42 },
      "fill.level above 1": { engine: "geometric", container: { shape: "circle", radius: 0.1 }, fill: { level: 2 } },
      "unknown container shape": { engine: "geometric", container: { shape: "banana", radius: 0.1 }, fill: { level: 0.3 } },
      "negative radius": { engine: "geometric", container: { shape: "circle", radius: -1 }, fill: { level: 0.3 } },
      "scene is an array": [1, 2],
    };
    for (const [what, s] of Object.entries(refuse)) ok(!scene(s), `scene.schema.json refuses: ${what}`);
  }

  const resultFiles = listJson(path.join(schemaDir, "examples", "results"));
  if (resultFiles.length) {
    const result = byName["result.schema.json"] ? ajv.getSchema(byName["result.schema.json"]) : null;
    if (ok(result, "schema/result.schema.json exists and compiles (examples/results/ has files)")) {
      for (const f of resultFiles) {
        const ex = readJson(f);
        if (ex === undefined) continue;
        ok(result(ex), `examples/results/${path.basename(f)} is a valid result`, fmtErrors(result.errors));
      }
    }
  } else {
    console.log("note: no schema/examples/results/*.json; result.schema.json is only compiled");
  }

  // The examples are also acceptable request bodies of POST /jobs as the
  // OpenAPI document describes them (OAS 3.1 schemas are 2020-12).
  const body = openapi?.paths?.["/jobs"]?.post?.requestBody?.content?.["application/json"]?.schema;
  if (body && String(openapi.openapi).startsWith("3.1")) {
    const a2 = newAjv();
    const fix = (s) => JSON.parse(JSON.stringify(s).replace(/"#\/components\/schemas\//g, '"urn:tumbler:openapi#/$defs/'));
    a2.addSchema({ $id: "urn:tumbler:openapi", $defs: fix(openapi.components?.schemas || {}) });
    let v;
    try {
      v = a2.compile(fix(body));
    } catch (e) {
      ok(false, "POST /jobs request schema compiles", e.message);
    }
    if (v) for (const f of examples) {
      const ex = readJson(f);
      if (ex !== undefined) ok(v(ex), `examples/${path.basename(f)} fits the POST /jobs request schema`, fmtErrors(v.errors));
    }
  }
}

const openapi = await checkOpenApi().catch((e) => {
  ok(false, "OpenAPI checks ran", e.stack);
});
try {
  checkSchemas(openapi);
} catch (e) {
  ok(false, "schema checks ran", e.stack);
}
console.log(`schema: ${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
