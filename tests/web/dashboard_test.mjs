// The dashboard in a real browser: Debian's chromium (headless, WebGL through SwiftShader)
// driven by playwright-core against `ttvision serve` on the simulated rig.
//
//   node tests/web/dashboard_test.mjs --binary build/bin/ttvision --web-root web/dist \
//        --artifacts build/test-artifacts/web [--memory-seconds 300]
//
// Default: no console errors; the WebGL canvas is not blank and changes; a stroke label appears;
// the page keeps up with the stream; previews with overlays; a recording started and stopped in
// the page is listed by GET /api/recordings; a calibration started in the page shows progress;
// 1280x800 and a tablet in landscape fit. With --memory-seconds N it instead watches the page's
// memory for N seconds at the full stream rate (the long test). Screenshots go to --artifacts.
import { spawn } from "node:child_process";
import { createServer } from "node:net";
import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { createRequire } from "node:module";
import { mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { gzipSync } from "node:zlib";
import { tmpdir } from "node:os";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { decodePng, describe as describeImage, difference } from "./png.mjs";

const here = dirname(fileURLToPath(import.meta.url));
const args = Object.fromEntries(process.argv.slice(2).reduce((pairs, a, i, all) => {
  if (a.startsWith("--")) pairs.push([a.slice(2), all[i + 1]]);
  return pairs;
}, []));
const binary = resolve(args.binary ?? "build/bin/ttvision");
const webRoot = resolve(args["web-root"] ?? join(here, "..", "..", "web", "dist"));
const artifacts = resolve(args.artifacts ?? "test-artifacts/web");
const chromiumPath = args.chromium ?? "/usr/bin/chromium";
const memorySeconds = Number(args["memory-seconds"] ?? 0);
const { chromium } = createRequire(join(here, "..", "..", "web", "package.json"))("playwright-core");

const TOKEN = "browser-test-token";
const STROKES = ["Counter hit", "Left spin", "Right spin", "Top spin", "Back spin"];

// A port free now, so that a restarted server can take the same one.
function freePort() {
  return new Promise((done) => {
    const s = createServer().listen(0, "127.0.0.1", () => {
      const { port } = s.address();
      s.close(() => done(port));
    });
  });
}

function startServer(dir, port) {
  const config = join(dir, "ttvision.yaml");
  writeFileSync(config, `log_level: warning
server:
  host: 127.0.0.1
  token: ${TOKEN}
  recordings_dir: ${dir}/recordings
  web_root: ${webRoot}
source:
  type: sim
  scenario: rally
  image_width: ${memorySeconds ? 320 : 640}
  image_height: ${memorySeconds ? 256 : 512}
calibration:
  file: ${dir}/calibration/rig.yaml
  intrinsics_views: 4
  intrinsics_coverage: 0.2
`);
  const child = spawn(binary, ["serve", "--config", config, "--port", String(port)], { stdio: ["ignore", "pipe", "pipe"] });
  const errors = [];
  child.stderr.on("data", (d) => errors.push(String(d)));
  return new Promise((resolvePort, reject) => {
    const timer = setTimeout(() => reject(new Error(`serve did not start: ${errors.join("")}`)), 120000);
    let out = "";
    child.stdout.on("data", (d) => {
      out += String(d);
      const m = out.match(/listening on http:\/\/[^:]+:(\d+)/);
      if (m) {
        clearTimeout(timer);
        resolvePort({ child, port: Number(m[1]), errors });
      }
    });
    child.on("exit", (code) => reject(new Error(`serve exited with ${code}: ${errors.join("")}`)));
  });
}

async function until(what, fn, timeoutMs, everyMs = 250) {
  const deadline = Date.now() + timeoutMs;
  let last;
  while (Date.now() < deadline) {
    last = await fn();
    if (last) return last;
    await new Promise((r) => setTimeout(r, everyMs));
  }
  throw new Error(`timed out after ${timeoutMs / 1000} s waiting for ${what}`);
}

describe("dashboard", { concurrency: false }, () => {
  let dir, server, base, browser, page;
  const consoleErrors = [];
  let expectRefusal = false;
  let expectOutage = false;

  before(async () => {
    mkdirSync(artifacts, { recursive: true });
    dir = mkdtempSync(join(tmpdir(), "ttv-web-"));
    server = await startServer(dir, await freePort());
    base = `http://127.0.0.1:${server.port}`;
    browser = await chromium.launch({
      executablePath: chromiumPath,
      headless: true,
      args: ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--ignore-gpu-blocklist"],
    });
    page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    page.on("console", (m) => {
      // The one refusal the test asks for (a wrong token) is logged by the browser as a 401, and
      // while the server restarts the browser logs the failed connection attempts.
      if (m.type() !== "error" || (expectRefusal && /status of 401/.test(m.text())) || expectOutage) return;
      consoleErrors.push(m.text());
    });
    page.on("pageerror", (e) => consoleErrors.push(String(e)));
    await page.goto(base + "/");
    await until("the stream to be live", () => page.locator("#conn-state").textContent().then((t) => t === "live"), 30000);
  });

  after(async () => {
    await browser?.close();
    if (server) {
      server.child.kill("SIGTERM");
      await new Promise((r) => server.child.once("exit", r));
    }
    if (dir) rmSync(dir, { recursive: true, force: true });
  });

  test("bundle size", () => {
    let total = 0, gzipped = 0;
    for (const f of readdirSync(join(webRoot, "assets"))) {
      const data = readFileSync(join(webRoot, "assets", f));
      total += data.length;
      gzipped += gzipSync(data).length;
      console.log(`bundle: ${f} ${(data.length / 1024).toFixed(1)} KiB, ${(gzipSync(data).length / 1024).toFixed(1)} KiB gzipped`);
    }
    console.log(`bundle: ${(total / 1024).toFixed(1)} KiB in all, ${(gzipped / 1024).toFixed(1)} KiB gzipped`);
    assert.ok(total < 2 * 1024 * 1024, "the bundle passed 2 MiB");
  });

  if (memorySeconds > 0) {
    test(`memory does not grow over ${memorySeconds} s at the full stream rate`, async () => {
      await page.click("#tabbtn-cameras");
      const cdp = await page.context().newCDPSession(page);
      await cdp.send("Performance.enable");
      const sample = async () => {
        await cdp.send("HeapProfiler.collectGarbage");
        const { metrics } = await cdp.send("Performance.getMetrics");
        const m = Object.fromEntries(metrics.map((x) => [x.name, x.value]));
        const counters = await page.evaluate(() => window.ttvision.counters.frames);
        return { heapMiB: m.JSHeapUsedSize / 2 ** 20, nodes: m.Nodes, listeners: m.JSEventListeners, frames: counters };
      };
      await new Promise((r) => setTimeout(r, 20000));  // warm-up: caches, JIT, the trail fills
      const samples = [await sample()];
      const step = Math.max(10, Math.floor(memorySeconds / 10));
      for (let t = step; t <= memorySeconds; t += step) {
        await new Promise((r) => setTimeout(r, step * 1000));
        samples.push(await sample());
        const s = samples[samples.length - 1];
        console.log(`memory: t=${t} s heap ${s.heapMiB.toFixed(1)} MiB, ${s.nodes} nodes, ${s.listeners} listeners, ${s.frames} frames`);
      }
      const stream = await page.evaluate(() => window.ttvision.stream);
      console.log(`memory: ${stream.messages} messages received, ${stream.gaps} skipped by the server`);
      const first = samples[0], last = samples[samples.length - 1];
      const peakLate = Math.max(...samples.slice(Math.floor(samples.length / 2)).map((s) => s.heapMiB));
      assert.ok(last.heapMiB < first.heapMiB * 1.25 + 4, `heap grew from ${first.heapMiB.toFixed(1)} to ${last.heapMiB.toFixed(1)} MiB`);
      assert.ok(peakLate < first.heapMiB * 1.5 + 8, `heap peaked at ${peakLate.toFixed(1)} MiB in the second half`);
      assert.ok(last.nodes < first.nodes * 1.2 + 200, `DOM nodes grew from ${first.nodes} to ${last.nodes}`);
      assert.deepEqual(consoleErrors, []);
    });
    return;
  }

  test("the 3D view is drawn and moves", async () => {
    await until("a ball in the 3D view", () => page.evaluate(() => window.ttvision.counters.ballsApplied > 20), 30000);
    const canvas = page.locator("#view canvas");
    const a = decodePng(await canvas.screenshot());
    await new Promise((r) => setTimeout(r, 1500));
    const b = decodePng(await canvas.screenshot());
    const stats = describeImage(a);
    console.log(`canvas ${a.width}x${a.height}: ${stats.colours} colours, ${(100 * stats.nonBackground).toFixed(1)} % not background, ` +
      `${(100 * difference(a, b)).toFixed(2)} % changed in 1.5 s`);
    assert.ok(stats.colours > 40, `only ${stats.colours} colours: the canvas looks blank`);
    assert.ok(stats.nonBackground > 0.1, "the table should cover part of the canvas");
    assert.ok(difference(a, b) > 0.0002, "the canvas did not change between two moments");
  });

  test("a stroke label appears after a stroke", async () => {
    const label = await until("a stroke label", async () => {
      const t = await page.locator("#stroke-label").textContent();
      return STROKES.includes(t) ? t : null;
    }, 90000, 500);
    const counts = (await page.locator("#stroke-counts .count-n").allTextContents()).map(Number);
    assert.ok(counts.reduce((a, b) => a + b, 0) >= 1, `counts ${counts}`);
    assert.match(await page.locator("#stroke-summary").textContent(), /\d+ strokes in/);
    console.log(`stroke label "${label}", counts ${counts.join(" ")}`);
    await page.screenshot({ path: join(artifacts, "dashboard.png") });
  });

  test("the page keeps up with the stream", async () => {
    const take = () => page.evaluate(() => ({ ...window.ttvision.stream, lastSeq: 0, frames: window.ttvision.counters.frames,
      lag: window.ttvision.counters.lagMs, ball: window.ttvision.counters.byTopic.ball ?? 0,
      fps: window.ttvision.counters.status?.fps ?? 0 }));
    const a = await take();
    await new Promise((r) => setTimeout(r, 5000));
    const b = await take();
    const messages = b.messages - a.messages, gaps = b.gaps - a.gaps;
    console.log(`keeping up: ${(messages / 5).toFixed(0)} messages/s (${((b.ball - a.ball) / 5).toFixed(0)} ball/s at ` +
      `${b.fps.toFixed(0)} frame sets/s), ${gaps} skipped by the server, ${((b.frames - a.frames) / 5).toFixed(1)} frames/s drawn, ` +
      `newest ball ${b.lag} ms after publication`);
    assert.ok(messages > 0);
    assert.ok(gaps <= 0.02 * (messages + gaps), `the server skipped ${gaps} of ${messages + gaps} messages for the page`);
    assert.ok(b.frames > a.frames, "no animation frame was drawn");
  });

  test("camera previews with detection overlays and health", async () => {
    await page.click("#tabbtn-cameras");
    await until("previews", () => page.evaluate(() => window.ttvision.imagesShown() >= 8), 30000);
    await until("camera health", () => page.locator(".camera-card .health").first().textContent().then((t) => /fps/.test(t)), 10000);
    const cards = await page.locator(".camera-card").count();
    assert.equal(cards, 4);
    const state = await page.locator(".camera-card .pill").first().textContent();
    assert.equal(state, "streaming");
    await page.screenshot({ path: join(artifacts, "cameras.png") });
  });

  test("sign in, then record in the page: GET /api/recordings lists it", async () => {
    await page.click("#tabbtn-control");
    expectRefusal = true;
    await page.fill("#token", "wrong");
    await page.click("#signin");
    await until("the refusal", () => page.locator("#auth-message").textContent().then((t) => /401/.test(t)), 10000);
    expectRefusal = false;
    await page.fill("#token", TOKEN);
    await page.click("#signin");
    await until("signed in", () => page.locator("#auth-state").textContent().then((t) => t === "signed in"), 10000);
    await page.click("#rec-start");
    const live = await until("recording", async () => {
      const t = await page.locator("#rec-live").textContent();
      return /^Recording \S+: .*messages/.test(t) ? t : null;
    }, 15000);
    const id = live.match(/^Recording (\S+):/)[1];
    await new Promise((r) => setTimeout(r, 2000));
    await page.click("#rec-stop");
    await until("stopped", () => page.locator("#rec-live").textContent().then((t) => t.startsWith("Stopped")), 15000);
    const { recordings } = await (await fetch(`${base}/api/recordings`)).json();
    const mine = recordings.find((r) => r.id === id);
    assert.ok(mine, `GET /api/recordings does not list ${id}: ${JSON.stringify(recordings)}`);
    assert.equal(mine.state, "RECORDING_STATE_STOPPED");
    assert.ok(Number(mine.bytes) > 1000 && Number(mine.messages) > 10, JSON.stringify(mine));
    await until("the list in the page", () => page.locator(`tr[data-recording="${id}"] a`).count().then((n) => n === 1), 5000);
    const href = await page.locator(`tr[data-recording="${id}"] a`).getAttribute("href");
    const download = await page.evaluate(async (h) => (await fetch(h)).arrayBuffer().then((b) => b.byteLength), href);
    assert.equal(download, Number(mine.bytes));
    console.log(`recording ${id}: ${mine.bytes} bytes, ${mine.messages} messages, downloaded from the page`);
  });

  test("a calibration started in the page shows progress", async () => {
    await page.selectOption("#cal-mode", "intrinsics");
    await page.click("#cal-start");
    // Progress from the /calibration topic: the session's state and, per camera, the board
    // found in the newest frame set or views kept.
    const progress = await until("the board found or views kept", async () => {
      const rows = await page.evaluate(() => [...document.querySelectorAll("#cal-cameras tr")].slice(1)
        .map((tr) => [...tr.cells].map((td) => td.textContent.trim())));
      const state = await page.locator("#cal-state").textContent();
      const progressing = rows.some(([, views, , , , board]) => Number(views) > 0 || board === "seen");
      return /Session cal-\S+ · intrinsics · collecting/.test(state) && rows.length === 4 && progressing ? { state, rows } : null;
    }, 90000, 250);
    console.log(`calibration: ${progress.state}; ${progress.rows.map((r) => r.join(" ")).join(" | ")}`);
    await page.screenshot({ path: join(artifacts, "calibration.png") });
    await page.click("#cal-cancel");
    await until("cancelled", () => page.locator("#cal-state").textContent().then((t) => /cancelled/.test(t)), 15000);
  });

  test("1280x800 and a tablet in landscape fit without scrolling sideways", async () => {
    await page.click("#tabbtn-strokes");
    for (const [w, h] of [[1280, 800], [1180, 820], [1024, 768]]) {
      await page.setViewportSize({ width: w, height: h });
      await new Promise((r) => setTimeout(r, 300));
      const fit = await page.evaluate(() => {
        const label = document.getElementById("stroke-label").getBoundingClientRect();
        const view = document.querySelector("#view canvas").getBoundingClientRect();
        return { scrollWidth: document.documentElement.scrollWidth, labelRight: label.right, labelBottom: label.bottom,
                 viewWidth: view.width, viewHeight: view.height };
      });
      assert.ok(fit.scrollWidth <= w, `${w}x${h}: the page is ${fit.scrollWidth} px wide`);
      assert.ok(fit.labelRight <= w && fit.labelBottom <= h, `${w}x${h}: the stroke label is off screen`);
      assert.ok(fit.viewWidth >= 0.5 * w && fit.viewHeight >= 0.6 * h, `${w}x${h}: the 3D view is ${fit.viewWidth}x${fit.viewHeight}`);
      await page.screenshot({ path: join(artifacts, `dashboard-${w}x${h}.png`) });
    }
  });

  test("the page reconnects by itself when the server restarts", async () => {
    const before = await page.evaluate(() => window.ttvision.stream.reconnects);
    expectOutage = true;
    server.child.kill("SIGTERM");
    await new Promise((r) => server.child.once("exit", r));
    await until("the page to notice", () => page.locator("#conn-state").textContent().then((t) => t === "reconnecting"), 10000);
    server = await startServer(dir, server.port);
    await until("live again", () => page.locator("#conn-state").textContent().then((t) => t === "live"), 30000);
    const messages = await page.evaluate(() => window.ttvision.stream.messages);
    await until("messages after the restart", () => page.evaluate((m) => window.ttvision.stream.messages > m + 20, messages), 20000);
    expectOutage = false;
    assert.equal(await page.evaluate(() => window.ttvision.stream.reconnects), before + 1);
  });

  test("no console errors", () => {
    assert.deepEqual(consoleErrors, []);
  });
});
