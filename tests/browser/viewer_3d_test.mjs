// The viewer's 3D view in a real headless Chromium (WebGL through SwiftShader): a live 3D run is drawn, orbiting
// and zooming change the picture, a click selects a drone and shows its field's three slices and 27 pooled values,
// the top view is one click away, and `maf view` replays the recorded run in 3D.
// Usage: node viewer_3d_test.mjs --maf PATH --source DIR --artefacts DIR
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";
import { arg, children, freePort, sleep, startMaf, waitFor } from "./support.mjs";

const maf = arg("maf"), source = arg("source"), artefacts = arg("artefacts");
fs.mkdirSync(artefacts, { recursive: true });
const work = fs.mkdtempSync(path.join(os.tmpdir(), "maf-browser-3d-"));

/// circle_around_center_3d in real time, B and C publishing their fields, recorded for the replay.
function experiment(seconds) {
  const config = JSON.parse(fs.readFileSync(path.join(source, "experiments", "circle_around_center_3d.json"), "utf8"));
  config.run = { name: "browser_3d", duration: seconds };
  for (const a of config.agents) {
    const c = a.params.config;
    if (c.agent_id === "B" || c.agent_id === "C") Object.assign(c, { record_field: true, publish_field: true });
  }
  config.log_handlers = [{ class_name: "PositionLogger" }, { class_name: "FieldStateLogger", params: { config: { agent_id: "B" } } }];
  const file = path.join(work, "browser_3d.json");
  fs.writeFileSync(file, JSON.stringify(config));
  return file;
}

/// The 3D canvas as the page drew it, 4 x 4 pixel blocks averaged to grey levels, and what it holds: pixels other
/// than the background and pixels of the points of interest's orange.
async function picture(page) {
  return page.evaluate(() => {
    const gl = document.getElementById("arena3d-canvas"), c = document.createElement("canvas");
    c.width = gl.width; c.height = gl.height;
    const g = c.getContext("2d"); g.drawImage(gl, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data, grey = [];
    let ink = 0, orange = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (Math.abs(d[i] - 250) + Math.abs(d[i + 1] - 250) + Math.abs(d[i + 2] - 250) > 12) ++ink;
      if (d[i] > 230 && d[i + 1] > 130 && d[i + 1] < 175 && d[i + 2] < 40) ++orange;
    }
    for (let y = 0; y < c.height; y += 4) for (let x = 0; x < c.width; x += 4) {
      const o = 4 * (y * c.width + x); grey.push((d[o] + d[o + 1] + d[o + 2]) / 3);
    }
    return { ink, orange, grey };
  });
}
const changed = (a, b) => a.grey.filter((v, i) => Math.abs(v - b.grey[i]) > 20).length / a.grey.length;
/// The page's drawings so far: a change has been drawn once this grows.
const drawn = (page) => page.evaluate(() => window.mafViewer.drawCount);
const camera = (page) => page.evaluate(() => {
  const t = window.mafViewer.three;
  return { position: t.camera.position.toArray(), distance: t.camera.position.distanceTo(t.controls.target) };
});
/// Where agent `id` is on the screen, in page coordinates.
const onScreen = (page, id) => page.evaluate((who) => {
  const s = window.mafViewer, [sx, sy] = s.project3d(s.positions[s.ids.indexOf(who)]);
  const r = document.getElementById("arena3d-canvas").getBoundingClientRect();
  return [r.left + sx, r.top + sy];
}, id);

const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", headless: true, args: ["--no-sandbox"] });
let failed = false;
try {
  const runDir = path.join(work, "run");
  const live = await startMaf(maf, ["run", experiment(25), "--out", runDir, "--viewer-port", String(await freePort())], /viewer: (http:\S+)/);
  const page = await browser.newPage({ viewport: { width: 1300, height: 800 } });
  page.on("pageerror", (e) => { failed = true; console.error("page error:", e.message); });
  const notFound = [];
  page.on("response", (r) => { if (r.status() >= 400) notFound.push(`${r.status()} ${r.url()}`); });
  await page.goto(live.url);

  // A 3D world's run opens in the 3D view: the box, the drones and the points of interest are drawn.
  await waitFor(page, "the 3D view of five drones", () => {
    const s = window.mafViewer;
    return s.three && s.spatial && s.ids.length === 5 && s.drawMs.length > 5 && s.trails.size === 5;
  }, undefined, 20000);
  assert(await page.isVisible("#arena3d-canvas") && !(await page.isVisible("#arena")), "the 3D canvas replaces the top view");
  const first = await picture(page);
  assert(first.ink > 3000, `the scene is drawn: ${first.ink} pixels`);
  assert(first.orange > 100, `the points of interest are drawn: ${first.orange} orange pixels`);
  const scene = await page.evaluate(() => {
    const t = window.mafViewer.three, s = window.mafViewer, colour = t.drones.geometry.getAttribute("color").array;
    return {
      drops: t.drops.geometry.drawRange.count, poiDrops: t.poiDrops.geometry.drawRange.count, trails: t.trails.geometry.drawRange.count,
      arrows: t.arrows.geometry.drawRange.count, speeds: s.velocities.map((v) => Math.hypot(...v)),
      z: s.positions.map((p) => p[2]), colours: s.ids.map((_, i) => Array.from(colour.slice(3 * i, 3 * i + 3))),
    };
  });
  assert.equal(scene.drops, 10, "a drop line from each drone to the floor");
  assert.equal(scene.poiDrops, 10, "and from each point of interest");
  assert(scene.trails > 10, `trails: ${scene.trails} vertices`);
  assert.equal(scene.arrows, 10, "a velocity arrow from each drone");
  assert(scene.speeds.every((v) => v <= 0.35 * Math.sqrt(3) + 1e-6), `speeds within the diagonals': ${scene.speeds}`);
  assert(scene.z.every((z) => z > 0.3 && z < 1.7) && Math.max(...scene.z) - Math.min(...scene.z) > 0.1, `heights ${scene.z}`);
  const low = scene.z.indexOf(Math.min(...scene.z)), high = scene.z.indexOf(Math.max(...scene.z));
  assert.notDeepEqual(scene.colours[low], scene.colours[high], "the colour tells the height");

  // Orbiting (a drag) turns the camera and changes the picture; the drag selects nothing.
  const box = await page.locator("#arena3d-canvas").boundingBox();
  const selectedBefore = await page.evaluate(() => window.mafViewer.selected);
  const before = await camera(page), count = await drawn(page);
  await page.mouse.move(box.x + 380, box.y + 300);
  await page.mouse.down();
  await page.mouse.move(box.x + 560, box.y + 250, { steps: 12 });
  await page.mouse.up();
  await waitFor(page, "a drawing after the drag", (n) => window.mafViewer.drawCount > n + 1, count);
  const orbited = await camera(page), turned = await picture(page);
  assert(Math.hypot(...orbited.position.map((v, i) => v - before.position[i])) > 0.5, "the camera moved");
  assert(Math.abs(orbited.distance - before.distance) < 1e-3 * before.distance, "orbiting keeps the distance to the target");
  assert(changed(first, turned) > 0.02, `the picture changed: ${changed(first, turned)} of it`);
  assert.equal(await page.evaluate(() => window.mafViewer.selected), selectedBefore, "a drag is no click");
  await page.screenshot({ path: path.join(artefacts, "viewer_3d_orbited.png") });

  // The wheel zooms in (each turn of it by 5 %).
  await page.mouse.move(box.x + 380, box.y + 300);
  for (let k = 0; k < 5; ++k) { await page.mouse.wheel(0, -200); await sleep(50); }
  await waitFor(page, "the zoom", (d) => {
    const t = window.mafViewer.three; return t.camera.position.distanceTo(t.controls.target) < 0.9 * d;
  }, orbited.distance);

  // A click on C selects it and shows its field: three slices and the 27 pooled values.
  await page.click("#view-reset");
  await waitFor(page, "the view framed again", (d) => {
    const t = window.mafViewer.three; return Math.abs(t.camera.position.distanceTo(t.controls.target) - d) < 1e-6 * d;
  }, before.distance);
  const at = await onScreen(page, "C");
  await page.mouse.click(at[0], at[1]);
  await waitFor(page, "C's 3D field", () => {
    const s = window.mafViewer, f = s.field;
    return s.selected === "C" && f && f.agent === "C" && f.dimensions === 3 && f.pooled.length === 27 && f.slices && f.max > f.min;
  });
  assert.equal(await page.textContent("#label3d").then((t) => t.split(" ")[0]), "C", "the selected drone is labelled");
  const slices = await page.evaluate(() => ["slice-xy", "slice-xz", "slice-yz", "pooled27"].map((id) => {
    const c = document.getElementById(id), d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data, seen = new Set();
    for (let i = 0; i < d.length; i += 4 * 7) seen.add(`${d[i]},${d[i + 1]},${d[i + 2]}`);
    return seen.size;
  }));
  for (const [i, n] of slices.entries()) assert(n > 20, `field canvas ${i} is drawn: ${n} colours`);
  assert(!(await page.isVisible("#field")), "the 2D field canvas gives way to the slices");
  await page.screenshot({ path: path.join(artefacts, "viewer_3d.png") });

  // The top view is the 2D one, and back.
  await page.click("#view-top");
  assert(await page.isVisible("#arena") && !(await page.isVisible("#arena3d-canvas")));
  await waitFor(page, "the top view drawn", () => {
    const c = document.getElementById("arena"), d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i] === 0xd3 && d[i + 1] === 0x2f && d[i + 2] === 0x2f) ++n;  // the selected dot
    return n > 20;
  });
  await page.click("#view-3d");
  assert(await page.isVisible("#arena3d-canvas"));
  assert.deepEqual(notFound, [], "the page asked for nothing that is not there (three.js comes from the viewer)");
  await page.close();
  assert.equal(await live.child.exited, 0, `the live run failed:\n${live.child.output}`);

  // The replay of the recorded run is drawn in 3D, plays to its end, and shows B's recorded cube.
  const replay = await startMaf(maf, ["view", runDir, "--port", String(await freePort())], /open (http:\S+)/);
  const rp = await browser.newPage({ viewport: { width: 1300, height: 800 } });
  rp.on("pageerror", (e) => { failed = true; console.error("replay page error:", e.message); });
  await rp.goto(replay.url);
  await waitFor(rp, "the replay in 3D", () => window.mafViewer.three && window.mafViewer.frames > 100 && window.mafViewer.drawMs.length > 1, undefined, 20000);
  const heights = await rp.evaluate(() => window.mafViewer.positions.map((p) => p[2]));
  assert(heights.every((z) => z > 0.3), `the replay's frames carry heights: ${heights}`);
  assert((await picture(rp)).ink > 3000, "the replay is drawn");
  await rp.selectOption("#agent-select", "B");
  await waitFor(rp, "B's recorded cube", () => {
    const f = window.mafViewer.field; return f && f.agent === "B" && f.dimensions === 3 && f.pooled.length === 27;
  });
  await rp.selectOption("#speed", "16");
  await rp.click("#play");
  await waitFor(rp, "the last frame", () => window.mafViewer.frame === window.mafViewer.frames - 1, undefined, 30000);
  await rp.close();
  replay.child.kill("SIGINT");
  assert.equal(await replay.child.exited, 0);
  assert(!failed, "the pages raised no script error");
  console.log("3D viewer tests passed; screenshots in", artefacts);
} catch (e) {
  console.error(e.stack || e.message);
  failed = true;
} finally {
  await browser.close();
  for (const c of children) if (c.exitCode === null) c.kill("SIGKILL");
  fs.rmSync(work, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
