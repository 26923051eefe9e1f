// How smoothly the page follows a large live run: updates per second in a headless Chromium, with
// 1,000 agents by default. A measurement, not a test. Usage:
//   node viewer_bench.mjs --maf PATH [--agents N] [--seconds S] [--decision-only] [--3d]
// (--3d: VirtualDrone3D in a 3D world, drawn by the page's 3D view)
// Reports the page's updates per second, how long drawing a frame takes, and how long a click holds the page.
import { spawn } from "node:child_process";
import fs from "node:fs";
import net from "node:net";
import os from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";

const option = (name, fallback) => { const i = process.argv.indexOf(`--${name}`); return i > 0 ? process.argv[i + 1] : fallback; };
const maf = option("maf"), agents = Number(option("agents", 1000)), seconds = Number(option("seconds", 10));
const decisionOnly = process.argv.includes("--decision-only"), spatial = process.argv.includes("--3d");
if (!maf) { console.error("usage: node viewer_bench.mjs --maf PATH [--agents N] [--seconds S] [--decision-only] [--3d]"); process.exit(2); }
const work = fs.mkdtempSync(path.join(os.tmpdir(), "maf-viewer-bench-"));
const side = Math.sqrt(agents / 2);
const area = { x_min: -side / 2, x_max: side / 2, y_min: -side / 2, y_max: side / 2, ...(spatial ? { z_min: 0, z_max: 2 } : {}) };
const heights = spatial ? { z_min: 0.3, z_max: 1.7 } : {};
const config = {
  run: { name: "viewer_bench", duration: seconds + 60 },  // ended by SIGINT once measured
  environments: [{ class_name: "FieldModulationEnvironment", params: { config: { space_limit: area, modulations: { uniform: { count: Math.round(side * side), ...area, ...heights, seed: 1 } } } } }],
  agents: [{ class_name: spatial ? "VirtualDrone3D" : "VirtualDrone2D", count: agents, params: { config: { agent_id: "d{i}", initial_position: { uniform: { x_min: area.x_min, x_max: area.x_max, y_min: area.y_min, y_max: area.y_max, seed: 2 } }, ...(decisionOnly ? { record_field: false, publish_field: false } : {}) }, controller: { class_name: "HillClimbingController" } } }],
};
fs.writeFileSync(path.join(work, "bench.json"), JSON.stringify(config));
const port = await new Promise((r) => { const s = net.createServer(); s.listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => r(p)); }); });
const run = spawn(maf, ["run", path.join(work, "bench.json"), "--out", path.join(work, "run"), "--viewer-port", String(port), "--log-level", "warn"], { stdio: ["ignore", "pipe", "inherit"] });
await new Promise((resolve) => run.stdout.on("data", (d) => { if (String(d).includes("viewer:")) resolve(); }));
const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", headless: true, args: ["--no-sandbox"] });
const page = await browser.newPage({ viewport: { width: 1300, height: 800 } });
await page.goto(`http://127.0.0.1:${port}/`);
const opened = Date.now();
await page.waitForFunction(([n, three]) => window.mafViewer.ids.length === n && window.mafViewer.updates > 0 && (!three || window.mafViewer.three), [agents, spatial], { timeout: 60000 });
const firstFrameS = (Date.now() - opened) / 1000;
await new Promise((r) => setTimeout(r, 2000));  // past the first frames
const samples = [];
for (let s = 0; s < seconds; ++s) {
  const before = await page.evaluate(() => window.mafViewer.updates);
  await new Promise((r) => setTimeout(r, 1000));
  samples.push((await page.evaluate(() => window.mafViewer.updates)) - before);
}
const draws = await page.evaluate(() => [...window.mafViewer.drawMs]);
// Responsiveness: from a click on the arena (select the nearest agent) to the next frame painted after it.
const click = await page.evaluate(() => new Promise((resolve) => {
  const start = performance.now(), a = document.getElementById(window.mafViewer.three ? "arena3d-canvas" : "arena"), r = a.getBoundingClientRect();
  const at = { clientX: r.left + r.width / 2, clientY: r.top + r.height / 2 };
  a.dispatchEvent(new PointerEvent("pointerdown", at));
  a.dispatchEvent(new MouseEvent("click", at));
  requestAnimationFrame(() => requestAnimationFrame(() => resolve(performance.now() - start)));
}));
const bytes = (await (await fetch(`http://127.0.0.1:${port}/api/state`)).text()).length;
await browser.close();
run.kill("SIGINT");
await new Promise((r) => run.on("exit", r));
// The run's own side: the share of the components' periods it skipped, with the browser on the same machine.
const summary = JSON.parse(fs.readFileSync(path.join(work, "run", "summary.json"), "utf8"));
let steps = 0, skipped = 0;
for (const c of summary.components) { steps += c.steps; skipped += c.skipped; }
fs.rmSync(work, { recursive: true, force: true });
const sorted = [...samples].sort((a, b) => a - b);
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
console.log(JSON.stringify({
  agents, seconds, decision_only: decisionOnly, spatial, first_frame_s: firstFrameS, updates_per_s: samples,
  median_updates_per_s: sorted[Math.floor(sorted.length / 2)], median_draw_ms: median(draws),
  longest_draw_ms: Math.max(...draws), click_ms: click, frame_bytes: bytes,
  run_skipped_share: skipped / Math.max(1, steps + skipped), run_cpu_s: summary.cpu_s, run_wall_s: summary.wall_s,
}, null, 2));
