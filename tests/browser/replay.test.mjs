// Browser test of replay.html: opens the page from disk in headless
// Chromium (Debian's /usr/bin/chromium, or $CHROMIUM), and checks that
//  - the page logs no console error and throws no uncaught exception,
//  - it asks for nothing over the network (the file is self-contained),
//  - the 3-D view is drawn with WebGL and a screenshot of it is not blank,
//  - moving the timeline slider changes the picture and the state text,
//  - the camera frames the whole workspace box at wide, common and tall
//    window sizes.
// Usage: node replay.test.mjs RUN_DIR/replay.html [SCREENSHOT_DIR]
import { chromium } from "playwright-core";
import { writeFileSync } from "node:fs";
import { resolve } from "node:path";
import { pathToFileURL } from "node:url";

const [page_path, shots] = process.argv.slice(2);
if (!page_path) {
  console.error("usage: node replay.test.mjs REPLAY_HTML [SCREENSHOT_DIR]");
  process.exit(2);
}
const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures.push(what);
};

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  // A closed network: no background connections. WebGL through ANGLE's
  // software renderer, as on a machine without a GPU.
  args: [
    "--no-sandbox", "--disable-gpu-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
    "--disable-quic",
  ],
});
try {
  const context = await browser.newContext({ viewport: { width: 1200, height: 800 } });
  const page = await context.newPage();
  const errors = [];
  const requests = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(`console: ${m.text()}`); });
  page.on("pageerror", (e) => errors.push(`exception: ${e.message}`));
  page.on("request", (r) => {
    const url = r.url();
    if (!url.startsWith("file:") && !url.startsWith("data:") && !url.startsWith("blob:")) requests.push(url);
  });
  const started = Date.now();
  await page.goto(pathToFileURL(resolve(page_path)).href);
  await page.waitForFunction(() => document.body.dataset.ready === "1", null, { timeout: 20000 });
  const state = await page.evaluate(() => ({ webgl: window.skyrelayReplay.webgl, frames: window.skyrelayReplay.frames }));
  console.log(`loaded in ${Date.now() - started} ms, ${state.frames} frames`);
  check(state.webgl, "the 3-D view has a WebGL context");
  check(state.frames > 1, "the page holds the run's frames");

  const view = page.locator("#view");
  const first = await view.screenshot();
  const timeBefore = await page.locator("#time").textContent();

  // Move the timeline two thirds along, as a person dragging the slider.
  const slider = page.locator("#timeline");
  await slider.fill(String(Math.floor((2 * (state.frames - 1)) / 3)));
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const second = await view.screenshot();
  const timeAfter = await page.locator("#time").textContent();
  const frame = await page.evaluate(() => window.skyrelayReplay.frame());

  // Decode both screenshots in a blank page and compare their pixels.
  const decoder = await context.newPage();
  const stats = await decoder.evaluate(async ([a, b]) => {
    const pixels = async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement("canvas");
      c.width = img.width;
      c.height = img.height;
      const g = c.getContext("2d");
      g.drawImage(img, 0, 0);
      return { w: img.width, h: img.height, d: g.getImageData(0, 0, img.width, img.height).data };
    };
    const [p, q] = [await pixels(a), await pixels(b)];
    const colours = new Set();
    let changed = 0;
    const bg = [p.d[0], p.d[1], p.d[2]];
    let differentFromCorner = 0;
    for (let i = 0; i < p.d.length; i += 4) {
      colours.add((p.d[i] >> 3) * 1024 + (p.d[i + 1] >> 3) * 32 + (p.d[i + 2] >> 3));
      if (Math.abs(p.d[i] - bg[0]) + Math.abs(p.d[i + 1] - bg[1]) + Math.abs(p.d[i + 2] - bg[2]) > 30) differentFromCorner++;
      if (Math.abs(p.d[i] - q.d[i]) + Math.abs(p.d[i + 1] - q.d[i + 1]) + Math.abs(p.d[i + 2] - q.d[i + 2]) > 30) changed++;
    }
    const n = p.d.length / 4;
    return { w: p.w, h: p.h, colours: colours.size, drawn: differentFromCorner / n, changed: changed / n };
  }, [first.toString("base64"), second.toString("base64")]);
  console.log(`screenshot ${stats.w}x${stats.h}: ${stats.colours} colours, ${(100 * stats.drawn).toFixed(1)} % unlike the background; ` +
    `${(100 * stats.changed).toFixed(2)} % of pixels changed after moving the timeline`);
  check(stats.colours >= 50 && stats.drawn > 0.05, "the screenshot is not blank");
  check(stats.changed > 0.002, "moving the timeline changes the picture");
  check(frame > 0 && timeBefore !== timeAfter, `the state text follows the timeline (${timeBefore} -> ${timeAfter})`);
  for (const [w, h] of [[1400, 900], [1920, 600], [600, 1000]]) {
    await page.setViewportSize({ width: w, height: h });
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    const corners = await page.evaluate(() => window.skyrelayReplay.cornersInView());
    const worst = Math.max(...corners.flat().map(Math.abs));
    check(worst <= 1, `at ${w}x${h} the workspace box is in view (corners reach ${worst.toFixed(2)} of the half-width)`);
  }
  check(errors.length === 0, `no console errors${errors.length ? ": " + errors.join("; ") : ""}`);
  check(requests.length === 0, `no network requests${requests.length ? ": " + requests.join(", ") : ""}`);
  if (shots) {
    writeFileSync(resolve(shots, "replay-start.png"), first);
    writeFileSync(resolve(shots, "replay-moved.png"), second);
  }
} finally {
  await browser.close();
}
if (failures.length) {
  console.error(`${failures.length} check(s) failed`);
  process.exit(1);
}
console.log("replay.html: all checks passed");
