// What the browser tests share: their arguments, free ports, maf started as a child whose URL they wait for,
// waiting on a page, and reading a CSV record.
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import fs from "node:fs";
import net from "node:net";

export const arg = (name) => { const i = process.argv.indexOf(`--${name}`); assert(i > 0, `--${name} is required`); return process.argv[i + 1]; };
export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
/// Every maf a test started, so that it can kill those still running at the end.
export const children = [];

export function freePort() {
  return new Promise((resolve) => { const s = net.createServer(); s.listen(0, "127.0.0.1", () => { const { port } = s.address(); s.close(() => resolve(port)); }); });
}

/// Starts `maf`; resolves with the child and the URL it prints once the line matching `ready` appears.
export function startMaf(maf, args, ready) {
  const child = spawn(maf, args, { stdio: ["ignore", "pipe", "pipe"] });
  children.push(child);
  child.output = "";
  child.exited = new Promise((resolve) => child.on("exit", (code) => resolve(code)));
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`maf ${args.join(" ")} printed no URL:\n${child.output}`)), 30000);
    const scan = (chunk) => {
      child.output += chunk;
      const m = child.output.match(ready);
      if (m) { clearTimeout(timer); resolve({ child, url: m[1] }); }
    };
    child.stdout.on("data", scan);
    child.stderr.on("data", (c) => { child.output += c; });
    child.on("exit", (code) => { clearTimeout(timer); reject(new Error(`maf exited with ${code}:\n${child.output}`)); });
  });
}

export async function waitFor(page, what, fn, arg, timeout = 15000) {
  try {
    await page.waitForFunction(fn, arg, { timeout, polling: 100 });
  } catch (e) {
    throw new Error(`timed out waiting for ${what}: ${e.message.split("\n")[0]}`);
  }
}

export function readCsv(file) {
  const [header, ...lines] = fs.readFileSync(file, "utf8").trim().split("\n");
  const keys = header.split(",");
  return lines.map((l) => Object.fromEntries(l.split(",").map((v, i) => [keys[i], v])));
}
