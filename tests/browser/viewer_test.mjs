// The web viewer in a real headless Chromium: a live run with the viewer, keyboard driving, hostile
// requests, reconnection to a restarted run, the replay of the recorded run, and `maf plot`'s figures.
// Usage: node viewer_test.mjs --maf PATH --source DIR --artefacts DIR
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import fs from "node:fs";
import net from "node:net";
import os from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";
import { arg, children, freePort, readCsv, sleep, startMaf as start, waitFor } from "./support.mjs";

const maf = arg("maf"), source = arg("source"), artefacts = arg("artefacts");
fs.mkdirSync(artefacts, { recursive: true });
const work = fs.mkdtempSync(path.join(os.tmpdir(), "maf-browser-"));
const startMaf = (args, ready) => start(maf, args, ready);

/// An experiment for the live run: default.json (with its keyboard agent X), real time, `seconds` long.
function experiment(seconds) {
  const config = JSON.parse(fs.readFileSync(path.join(source, "experiments", "default.json"), "utf8"));
  config.run = { ...(config.run || {}), name: "browser", duration: seconds };
  const file = path.join(work, `browser_${seconds}.json`);
  fs.writeFileSync(file, JSON.stringify(config));
  return file;
}

const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", headless: true, args: ["--no-sandbox"] });
let failed = false;
try {
  const port = await freePort();
  const runDir = path.join(work, "run");
  const live = await startMaf(["run", experiment(16), "--out", runDir, "--viewer-port", String(port)], /viewer: (http:\S+)/);
  const page = await browser.newPage({ viewport: { width: 1300, height: 800 } });
  page.on("pageerror", (e) => { failed = true; console.error("page error:", e.message); });
  const notFound = [];  // what the page itself asked for and did not get (a favicon, say)
  page.on("response", (r) => { if (r.status() === 404) notFound.push(r.url()); });
  await page.goto(live.url);

  // Every agent shows up.
  await waitFor(page, "nine agents", () => window.mafViewer.ids.length === 9 && window.mafViewer.updates > 3);
  const ids = await page.evaluate(() => window.mafViewer.ids);
  assert.deepEqual([...ids].sort(), ["1", "2", "3", "4", "A", "B", "C", "D", "X"]);
  const snapshot = await page.evaluate(() => ({ t: window.mafViewer.t, ids: window.mafViewer.ids, positions: window.mafViewer.positions }));

  // The tick rate is taken over the last seconds: statuses twice a second that see 4, 5 or 6 ticks of a 10 Hz
  // run (the cohort's steps are counted together) still read 10 Hz, not 8 or 12.
  const rate = await page.evaluate(() => {
    const s = window.mafViewer, saved = { history: s.statusHistory, status: s.status };
    s.statusHistory = [];
    for (let k = 0; k <= 20; ++k) {
      const wall = 1000 + 0.5 * k + (k % 2 ? 0.09 : 0.01), ticks = Math.floor(wall * 10 + 1e-9);
      showStatus(true, wall, { wall_s: wall, steps: 3 * ticks, components: 3, overruns: 0 });
    }
    const r = s.tickRate;
    s.statusHistory = saved.history; s.status = saved.status;
    return r;
  });
  assert(Math.abs(rate - 10) < 0.25, `a 10 Hz run shows ${rate} Hz`);

  // A second browser watches the same run.
  const other = await browser.newPage();
  await other.goto(live.url);
  await waitFor(other, "updates in a second browser", () => window.mafViewer.updates > 3);
  await other.close();

  // Clicking agent B's dot selects it and shows its field.
  const at = await page.evaluate(() => {
    const v = view(), s = window.mafViewer, i = s.ids.indexOf("B"), [sx, sy] = v.toScreen(...s.positions[i]);
    const c = document.getElementById("arena"), r = c.getBoundingClientRect();
    return [r.left + sx * r.width / c.width, r.top + sy * r.height / c.height];
  });
  await page.mouse.click(at[0], at[1]);
  await waitFor(page, "B's field", () => {
    const f = window.mafViewer.field;
    return window.mafViewer.selected === "B" && f && f.agent === "B" && f.pooled && f.pooled.length === 9 && f.max > f.min;
  });

  // Hostile and malformed requests get 4xx answers; the run goes on.
  const post = (body, type = "application/json") => fetch(`${live.url}api/key`, { method: "POST", headers: { "Content-Type": type }, body });
  assert.equal((await post("x".repeat(100000))).status, 413, "a huge body");
  assert.equal((await post("{not json")).status, 400, "bad JSON");
  assert.equal((await post(JSON.stringify({ agent: "X", action: "FRONT", extra: 1 }))).status, 400, "an unknown key");
  assert.equal((await post(JSON.stringify({ agent: "X", action: "UPWARDS" }))).status, 400, "an unknown action");
  assert.equal((await post(JSON.stringify({ agent: "A", action: "FRONT" }))).status, 404, "an agent no keyboard drives");
  assert.equal((await fetch(`${live.url}etc/passwd`)).status, 404, "an unknown path");
  assert.equal((await fetch(`${live.url}api/replay/field?agent=X&frame=1`)).status, 404, "replay routes of a live run");
  const raw = await new Promise((resolve) => {
    const s = net.connect(port, "127.0.0.1", () => s.write("GET /../../etc/passwd HTTP/1.1\r\nHost: x\r\n\r\n"));
    let text = ""; s.on("data", (d) => { text += d; s.end(); }); s.on("end", () => resolve(text)); s.on("error", () => resolve(text));
  });
  assert.match(raw, /^HTTP\/1\.1 400/, "a path with ..");
  const before = await page.evaluate(() => window.mafViewer.updates);
  await sleep(1000);
  assert((await page.evaluate(() => window.mafViewer.updates)) > before + 3, "the run kept streaming");

  // ArrowUp drives the keyboard agent X to +x (FRONT) and it sticks; Space stops it.
  await page.locator("body").click({ position: { x: 5, y: 5 } });
  const xIndex = ids.indexOf("X");
  const tUp = await page.evaluate(() => window.mafViewer.t);
  await page.keyboard.press("ArrowUp");
  await waitFor(page, "X moving FRONT", (i) => window.mafViewer.codes[i] === "5", xIndex, 5000);
  await sleep(2000);
  // Its velocity arrow points FRONT (+x, up on the screen), a second of flight long, as every drone's has one.
  const arrow = await page.evaluate((i) => {
    const s = window.mafViewer, v = view(), [x, y] = s.positions[i], [vx, vy] = s.velocities[i];
    const [sx, sy] = v.toScreen(x + 0.6 * vx, y + 0.6 * vy), c = document.getElementById("arena");
    return { vx, vy, count: s.arrowCount, pixel: [...c.getContext("2d").getImageData(Math.round(sx), Math.round(sy), 1, 1).data] };
  }, xIndex);
  assert(Math.abs(arrow.vx - 0.35) < 0.02 && Math.abs(arrow.vy) < 1e-6, `X flies FRONT at 0.35 m/s: ${arrow.vx}, ${arrow.vy}`);
  assert.equal(arrow.count, ids.length, "an arrow per drone");
  const [r, g, b] = arrow.pixel;
  assert(g > r + 20 && g > b + 20, `the arrow is drawn in green ahead of X: rgb(${arrow.pixel})`);
  const tSpace = await page.evaluate(() => window.mafViewer.t);
  await page.keyboard.press(" ");
  await waitFor(page, "X stopped", (i) => window.mafViewer.codes[i] === "4", xIndex, 5000);
  const tStopped = await page.evaluate(() => window.mafViewer.t);
  await page.screenshot({ path: path.join(artefacts, "viewer.png") });
  assert.deepEqual(notFound, [], "the page asked for nothing that is not there");
  assert.equal(await page.evaluate(() => typeof THREE + " " + getComputedStyle(document.getElementById("views")).display), "undefined none",
    "a 2D run looks as before: no 3D view, no three.js loaded");

  // The run ends by itself; the page says so, then reconnects to the next run on the same port.
  assert.equal(await live.child.exited, 0, `the live run failed:\n${live.child.output}`);
  await waitFor(page, "the page to show the run stopped", () => document.getElementById("run-state").textContent !== "running");
  const second = await startMaf(["run", experiment(6), "--out", path.join(work, "run2"), "--viewer-port", String(port)], /viewer: (http:\S+)/);
  const updates = await page.evaluate(() => window.mafViewer.updates);
  await waitFor(page, "the page to reconnect", (n) => window.mafViewer.connected && window.mafViewer.running && window.mafViewer.updates > n + 3, updates, 20000);
  assert.equal(await second.child.exited, 0, `the second run failed:\n${second.child.output}`);
  await page.close();

  // The page showed the positions the records hold.
  const rows = readCsv(path.join(runDir, "positions.csv"));
  snapshot.ids.forEach((id, i) => {
    const mine = rows.filter((r) => r.agent_id === id);
    const near = mine.reduce((a, b) => (Math.abs(b.time_s - snapshot.t) < Math.abs(a.time_s - snapshot.t) ? b : a));
    assert(Math.abs(near.time_s - snapshot.t) < 0.15, `a record of ${id} near t = ${snapshot.t}`);
    const d = Math.hypot(near.x - snapshot.positions[i][0], near.y - snapshot.positions[i][1]);
    assert(d < 0.08, `${id} at (${snapshot.positions[i]}) in the page, (${near.x}, ${near.y}) in the records`);
  });
  // ArrowUp moved X along +x only, and Space stopped it.
  const xs = rows.filter((r) => r.agent_id === "X").map((r) => ({ t: Number(r.time_s), x: Number(r.x), y: Number(r.y), a: r.action }));
  const at_ = (t) => xs.reduce((a, b) => (Math.abs(b.t - t) < Math.abs(a.t - t) ? b : a));
  const start = at_(tUp), pressed = at_(tSpace), end = xs[xs.length - 1];
  assert(start.x < -0.49 && start.x > -0.51, `X starts at rest at x = -0.5, found ${start.x}`);
  assert(pressed.x - start.x > 0.4, `X moved +x after ArrowUp: ${start.x} -> ${pressed.x}`);
  assert(Math.abs(pressed.y - start.y) < 1e-6, "X kept its y");
  assert(xs.some((r) => r.a === "FRONT" && r.t > tUp && r.t < tSpace), "X's action FRONT is in the records");
  const after = xs.filter((r) => r.t > tStopped + 0.3);
  assert(after.length > 5 && after.every((r) => r.a === "STOP" && Math.abs(r.x - end.x) < 1e-9), "X stays stopped after Space");

  // The replay of the recorded run reaches its last frame, and shows X's recorded field.
  const replayPort = await freePort();
  const replay = await startMaf(["view", runDir, "--port", String(replayPort)], /open (http:\S+)/);
  const rp = await browser.newPage({ viewport: { width: 1300, height: 800 } });
  rp.on("pageerror", (e) => { failed = true; console.error("replay page error:", e.message); });
  await rp.goto(replay.url);
  await waitFor(rp, "the replay's frames", () => window.mafViewer.frames > 100 && window.mafViewer.ids.length === 9);
  assert(!(await rp.isVisible("#estop")), "no stop button in a replay");
  await rp.selectOption("#agent-select", "X");
  await waitFor(rp, "X's recorded field", () => window.mafViewer.field && window.mafViewer.field.agent === "X" && window.mafViewer.field.pooled);
  await rp.selectOption("#speed", "16");
  await rp.click("#play");
  await waitFor(rp, "the last frame", () => window.mafViewer.frame === window.mafViewer.frames - 1, undefined, 30000);
  await rp.screenshot({ path: path.join(artefacts, "replay.png") });
  // A replayed frame's arrows are the velocities between it and the frame before: X's FRONT while it was driven.
  const replayed = await rp.evaluate(([t, id]) => {
    const s = window.mafViewer;
    let k = 0;
    for (let j = 0; j < replay.frames.length; ++j) if (Math.abs(replay.frames[j].t - t) < Math.abs(replay.frames[k].t - t)) k = j;
    replayFrame(k);
    return s.velocities[s.ids.indexOf(id)];
  }, [(tUp + tSpace) / 2 + 0.5, "X"]);
  assert(Math.abs(replayed[0] - 0.35) < 0.02 && Math.abs(replayed[1]) < 1e-6, `X's replayed velocity: ${replayed}`);
  await rp.close();
  replay.child.kill("SIGINT");
  assert.equal(await replay.child.exited, 0);

  // The emergency stop: Esc, or the button, ends the run, which fails saying why (the drones' side is in the
  // scenario tests).
  for (const how of ["Escape", "button"]) {
    const stopPort = await freePort();
    const run = await startMaf(["run", experiment(60), "--out", path.join(work, `stop_${how}`), "--viewer-port", String(stopPort)], /viewer: (http:\S+)/);
    const sp = await browser.newPage();
    sp.on("pageerror", (e) => { failed = true; console.error("stop page error:", e.message); });
    await sp.goto(run.url);
    await waitFor(sp, "the live run", () => window.mafViewer.updates > 3);
    assert(await sp.isVisible("#estop"), "the stop button shows in a live run");
    if (how === "Escape") { await sp.locator("body").click({ position: { x: 5, y: 5 } }); await sp.keyboard.press("Escape"); }
    else await sp.click("#estop");
    assert.equal(await run.child.exited, 1, `${how}: the run did not fail:\n${run.child.output}`);
    assert.match(run.child.output, /emergency stop \(the viewer's stop button\)/, how);
    await waitFor(sp, `${how}: the page to say the stop was sent`, () => document.getElementById("estop").textContent === "Emergency stop sent");
    await sp.close();
  }

  // A large swarm: the page takes 5,000 agents, draws them (as squares in one path), and a click on the
  // arena selects the nearest one.
  const side = 50, area = { x_min: -side / 2, x_max: side / 2, y_min: -side / 2, y_max: side / 2 };
  const swarmFile = path.join(work, "swarm.json");
  fs.writeFileSync(swarmFile, JSON.stringify({
    run: { name: "browser_swarm", duration: 30 },
    environments: [{ class_name: "FieldModulationEnvironment", params: { config: { space_limit: area, modulations: { uniform: { count: 2500, ...area, seed: 1 } } } } }],
    agents: [{ class_name: "VirtualDrone2D", count: 5000, params: { config: { agent_id: "d{i}", initial_position: { uniform: { ...area, seed: 2 } }, record_field: false, publish_field: false }, controller: { class_name: "HillClimbingController" } } }],
  }));
  const swarmPort = await freePort();
  const swarm = await startMaf(["run", swarmFile, "--out", path.join(work, "swarm"), "--viewer-port", String(swarmPort)], /viewer: (http:\S+)/);
  const sp = await browser.newPage({ viewport: { width: 1300, height: 800 } });
  sp.on("pageerror", (e) => { failed = true; console.error("swarm page error:", e.message); });
  await sp.goto(swarm.url);
  await waitFor(sp, "5,000 agents drawn", () => window.mafViewer.ids.length === 5000 && window.mafViewer.drawMs.length > 5, undefined, 30000);
  const blue = await sp.evaluate(() => {
    const c = document.getElementById("arena"), d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] === 0x15 && d[i + 1] === 0x65 && d[i + 2] === 0xc0) ++n;
    return n;
  });
  assert(blue > 5000, `the agents' dots are drawn: ${blue} pixels of their colour`);
  const pick = await sp.evaluate(() => {
    const v = view(), s = window.mafViewer, [sx, sy] = v.toScreen(...s.positions[1234]);
    const c = document.getElementById("arena"), r = c.getBoundingClientRect();
    return { id: s.ids[1234], at: [r.left + sx * r.width / c.width, r.top + sy * r.height / c.height] };
  });
  await sp.mouse.click(pick.at[0], pick.at[1]);
  await waitFor(sp, "an agent of the swarm selected", () => window.mafViewer.selected !== null && window.mafViewer.selected !== "d0");
  await sp.screenshot({ path: path.join(artefacts, "swarm.png") });
  await sp.close();
  swarm.child.kill("SIGINT");
  assert.equal(await swarm.child.exited, 0);

  // maf plot: the figures' size, a drawing, one legend entry (in its colour) per agent.
  const plotDir = path.join(artefacts, "plot");
  const plot = await new Promise((resolve) => {
    const c = spawn(maf, ["plot", runDir, "--out", plotDir]); let out = "";
    c.stdout.on("data", (d) => { out += d; }); c.on("exit", (code) => resolve({ code, out }));
  });
  assert.equal(plot.code, 0);
  const figures = JSON.parse(plot.out);
  assert.deepEqual(figures.legend.map((l) => l.agent), [...ids].sort());
  const png = fs.readFileSync(path.join(plotDir, "trajectories.png"));
  assert.equal(png.readUInt32BE(16), figures.width); assert.equal(png.readUInt32BE(20), figures.height);
  assert(fs.readFileSync(path.join(plotDir, "trajectories.svg"), "utf8").includes("<svg"));
  assert(fs.existsSync(path.join(plotDir, "fields_X.png")), "a contact sheet of X's fields");
  const img = await browser.newPage();
  const pixels = await img.evaluate(async ({ data, colours }) => {
    const im = new Image(); im.src = `data:image/png;base64,${data}`; await im.decode();
    const c = document.createElement("canvas"); c.width = im.width; c.height = im.height;
    const g = c.getContext("2d"); g.drawImage(im, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data, counts = Object.fromEntries(colours.map((k) => [k, 0]));
    let ink = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] < 250 || d[i + 1] < 250 || d[i + 2] < 250) ++ink;
      const hex = "#" + [d[i], d[i + 1], d[i + 2]].map((v) => v.toString(16).padStart(2, "0")).join("");
      if (hex in counts) ++counts[hex];
    }
    return { ink: ink / (d.length / 4), counts };
  }, { data: png.toString("base64"), colours: figures.legend.map((l) => l.colour) });
  assert(pixels.ink > 0.02, `the trajectories figure is drawn (${pixels.ink} of its pixels)`);
  for (const l of figures.legend) assert(pixels.counts[l.colour] > 200, `agent ${l.agent} in ${l.colour}: ${pixels.counts[l.colour]} pixels`);
  await img.close();
  assert(!failed, "the pages raised no script error");
  console.log("viewer tests passed; screenshots in", artefacts);
} catch (e) {
  console.error(e.stack || e.message);
  failed = true;
} finally {
  await browser.close();
  for (const c of children) if (c.exitCode === null) c.kill("SIGKILL");
  fs.rmSync(work, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
