// Opens one URL of a fresh daemon in headless chromium and prints the page's
// console, errors and the main element's text (a tool for the page's author).
// Usage: node debug.mjs TUMBLER_BIN PATH
import path from "node:path";
import { chromium } from "playwright-core";
import { startDaemon, sleep } from "./daemon.mjs";
const d = await startDaemon(path.resolve(process.argv[2]), []);
const b = await chromium.launch({ executablePath: "/usr/bin/chromium", headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"] });
const p = await b.newPage();
p.on("console", (m) => console.log("console:", m.type(), m.text()));
p.on("pageerror", (e) => console.log("pageerror:", e.message));
await p.goto(d.base + (process.argv[3] || "/"));
await sleep(2000);
console.log((await p.textContent("#main")).slice(0, 1500));
await b.close();
await d.stop();
