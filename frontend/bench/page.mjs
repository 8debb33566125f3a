// The page side of bench/frontend.py: first contentful paint, the studies list filled, and
// frame times while scrolling it to the end. Prints one JSON line.
import { mkdtempSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";

const URL_ = process.env.BENCH_URL;
const KEY = process.env.BENCH_KEY;
const N = Number(process.env.BENCH_STUDIES ?? 1000);

const context = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), "demdoe-bench-")), {
  executablePath: process.env.BENCH_CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  viewport: { width: 1400, height: 1000 },
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const fcp = (page) => page.evaluate(() => new Promise((ok) => {
  const e = performance.getEntriesByName("first-contentful-paint")[0];
  if (e) return ok(e.startTime);
  new PerformanceObserver((l) => ok(l.getEntries()[0].startTime)).observe({ type: "paint", buffered: true });
}));
try {
  const page = context.pages()[0] ?? (await context.newPage());
  await page.goto(URL_);
  await page.getByLabel("API key").waitFor();
  const fcpSignin = await fcp(page);

  const page2 = await context.newPage();
  await page2.addInitScript((k) => sessionStorage.setItem("demdoe.apiKey", k), KEY);
  const t0 = Date.now();
  await page2.goto(`${URL_}/#/studies`);
  const fcpStudies = await fcp(page2);
  await page2.getByText(`${N} of ${N} studies`).waitFor({ timeout: 120_000 });
  const listReady = Date.now() - t0;
  const rows = await page2.locator(".scroller tbody tr:not([aria-hidden])").count();
  // BENCH_PROFILE=FILE: a CPU profile of the scroll (open it in Chromium's DevTools)
  const cdp = process.env.BENCH_PROFILE ? await context.newCDPSession(page2) : null;
  if (cdp) {
    await cdp.send("Profiler.enable");
    await cdp.send("Profiler.start");
  }
  const frames = await page2.evaluate(async () => {
    const el = document.querySelector(".scroller");
    const times = [];
    let last = performance.now();
    for (let i = 0; i < 5000 && el.scrollTop + el.clientHeight < el.scrollHeight - 1; i++) {
      el.scrollTop += 300;
      await new Promise((r) => requestAnimationFrame(r));
      const now = performance.now();
      times.push(now - last);
      last = now;
    }
    return times;
  });
  if (cdp) {
    const { profile } = await cdp.send("Profiler.stop");
    writeFileSync(process.env.BENCH_PROFILE, JSON.stringify(profile));
  }
  // the same number of frames with nothing to do: what the machine gives an idle page
  const idle = await page2.evaluate(async (n) => {
    const times = [];
    let last = performance.now();
    for (let i = 0; i < n; i++) {
      await new Promise((r) => requestAnimationFrame(r));
      const now = performance.now();
      times.push(now - last);
      last = now;
    }
    return times.sort((a, b) => a - b)[Math.floor(n / 2)];
  }, frames.length);
  const lastRow = await page2.locator(".scroller tbody tr:not([aria-hidden])").last().textContent();
  if (!lastRow.includes("bench study 0000")) throw new Error(`the list did not reach its end: ${lastRow}`);
  const sorted = [...frames].sort((a, b) => a - b);
  const q = (p) => sorted[Math.min(sorted.length - 1, Math.floor(p * sorted.length))];
  console.log(JSON.stringify({
    fcp_signin_ms: fcpSignin, fcp_studies_ms: fcpStudies, list_ready_ms: listReady, rows_in_dom: rows,
    frames: frames.length, frame_p50_ms: q(0.5), frame_p95_ms: q(0.95), frame_max_ms: sorted[sorted.length - 1],
    frames_over_50ms: frames.filter((t) => t > 50).length, idle_frame_p50_ms: idle,
  }));
} finally {
  await context.close();
}
