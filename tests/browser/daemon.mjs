// Starts the real `tumbler serve` on a free loopback port with a fresh SQLite
// file, for the browser and HTTP tests. Returns {base, stop, dir, log()}.
import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

export async function startDaemon(bin, args = [], { token } = {}) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "tumbler-web-"));
  const extra = [...args];
  if (token) {
    fs.writeFileSync(path.join(dir, "tokens"), token + "\n");
    extra.push("--token-file", path.join(dir, "tokens"));
  }
  const p = spawn(bin, ["serve", "--listen", "127.0.0.1:0", "--db", path.join(dir, "t.db"), ...extra],
    { cwd: dir, stdio: ["ignore", "pipe", "pipe"] });
  let out = "", err = "";
  p.stderr.on("data", (d) => { err += d; });
  const base = await new Promise((resolve, reject) => {
    const t = setTimeout(() => reject(new Error("no 'listening on' line within 20 s")), 20000);
    p.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/listening on (http:\/\/127\.0\.0\.1:\d+)\n/);
      if (m) { clearTimeout(t); resolve(m[1]); }
    });
    p.on("exit", (c) => { clearTimeout(t); reject(new Error(`daemon exited ${c}: ${err}`)); });
  });
  const stop = async () => {
    if (p.exitCode !== null) return p.exitCode;
    const done = new Promise((r) => p.on("exit", (c, s) => r(c ?? s)));
    p.kill("SIGTERM");
    const t = setTimeout(() => p.kill("SIGKILL"), 10000);
    const c = await done;
    clearTimeout(t);
    fs.rmSync(dir, { recursive: true, force: true });
    return c;
  };
  return { base, stop, dir, log: () => err, proc: p };
}

// A tiny check counter: ok(cond, what) prints FAIL lines; finish() exits.
export function checker(name) {
  let passed = 0, failed = 0;
  const ok = (cond, what, detail) => {
    if (cond) passed++;
    else { failed++; console.log(`FAIL ${what}${detail !== undefined ? `\n     ${String(detail).slice(0, 600)}` : ""}`); }
    return cond;
  };
  const finish = () => {
    console.log(`${name}: ${passed} checks passed, ${failed} failed`);
    process.exit(failed || !passed ? 1 : 0);
  };
  return { ok, finish };
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
