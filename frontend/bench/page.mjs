// The page side of bench/frontend.py: first contentful paint, the studies list filled, and
// what scrolling it costs, against controls measured in the same run. Prints one JSON line.
//
// A loaded machine stretches every frame, so frame times alone cannot say whether the list
// janks. Each round therefore scrolls the list down from the top at each speed of
// BENCH_SPEEDS (px a frame: 300, a fast fling, 8 rows in and 8 out a frame; 100, about a
// mouse-wheel notch a frame, 2-3 rows), and measures, as controls on the same page and for
// as many frames,
//   - the list filtered to a tenth of its studies ("bench study 00": 100), scrolled down and
//     up at the same speed: a virtualised list costs the same per frame whatever its length;
//   - the page idle: what the machine's load alone does to a frame;
// all the same way: frame intervals (requestAnimationFrame), long tasks (PerformanceObserver),
// and Chromium's own counters for the renderer's main thread (CPU time, which waiting for a
// core does not inflate; script, style and layout time; the number of layouts). Rounds
// repeat, so a change in the machine's load falls on all of them. The rows in the DOM are
// counted at every step of a scroll.
//
// BENCH_AGAINST_URL (optional): a second server of the same studies serving another build of
// the dashboard (e.g. the one before a change). Every round then measures both builds, in
// alternating order, on a page each, so that their ratios come from one run.
import { mkdtempSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";

const URL_ = process.env.BENCH_URL;
const AGAINST = process.env.BENCH_AGAINST_URL || null;
const KEY = process.env.BENCH_KEY;
const N = Number(process.env.BENCH_STUDIES ?? 1000);
const ROUNDS = Number(process.env.BENCH_ROUNDS ?? 3);
const SPEEDS = (process.env.BENCH_SPEEDS ?? "300,100").split(",").map(Number);
const FRAME_MS = 1000 / 60;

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

/** Chromium's counters for the page (Performance.getMetrics): durations in ms, counts as is. */
async function counters(cdp) {
  const { metrics } = await cdp.send("Performance.getMetrics");
  const m = Object.fromEntries(metrics.map((x) => [x.name, x.value]));
  return {
    thread_ms: m.ThreadTime * 1000, script_ms: m.ScriptDuration * 1000, style_ms: m.RecalcStyleDuration * 1000,
    layout_ms: m.LayoutDuration * 1000, layouts: m.LayoutCount, style_recalcs: m.RecalcStyleCount, task_ms: m.TaskDuration * 1000,
  };
}

/** One animation frame per entry of ``positions``, the list scrolled to it first (null: not
 * scrolled); the intervals, long tasks and (when scrolling) the rows in the DOM at each step.
 * The positions are fixed beforehand: reading the scroller's size in the loop would force a
 * layout of its own each frame and be counted as the page's. */
function frameLoop(page, positions) {
  return page.evaluate(async (positions) => {
    const el = document.querySelector(".scroller");
    const long = [];
    const obs = new PerformanceObserver((l) => long.push(...l.getEntries().map((e) => e.duration)));
    obs.observe({ type: "longtask" });
    const times = [];
    const rows = [];
    let last = performance.now();
    for (const at of positions) {
      if (at !== null) el.scrollTop = at;
      await new Promise((r) => requestAnimationFrame(r));
      const now = performance.now();
      times.push(now - last);
      last = now;
      if (at !== null) rows.push(el.querySelectorAll("tbody tr:not([aria-hidden])").length);
    }
    await new Promise((r) => setTimeout(r, 0)); // the last long task reported
    obs.disconnect();
    return { times, rows, long };
  }, positions);
}

async function measured(page, cdp, positions) {
  const before = await counters(cdp);
  const loop = await frameLoop(page, positions);
  const after = await counters(cdp);
  const per = Object.fromEntries(Object.keys(before).map((k) => [k, (after[k] - before[k]) / positions.length]));
  return { ...loop, per_frame: per };
}

/** The scroller's range (px) as laid out now. */
const range = (page) => page.evaluate(() => {
  const el = document.querySelector(".scroller");
  el.scrollTop = 0;
  return el.scrollHeight - el.clientHeight;
});

/** ``frames`` positions ``step`` px apart, down from the top and back up, over ``max`` px. */
function pingPong(max, frames, step) {
  const out = [];
  for (let at = 0, dir = 1; out.length < frames; ) {
    at += dir * step;
    if (at >= max) { at = max; dir = -1; } else if (at <= 0) { at = 0; dir = 1; }
    out.push(at);
  }
  return out;
}

const q = (xs, p) => {
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(p * s.length))];
};
const median = (xs) => q(xs, 0.5);

/** A signed-in studies page of the build at ``base``, its whole list shown. */
async function studiesPage(base) {
  const page = await context.newPage();
  await page.addInitScript((k) => sessionStorage.setItem("demdoe.apiKey", k), KEY);
  const t0 = Date.now();
  await page.goto(`${base}/#/studies`);
  const fcpStudies = await fcp(page);
  await page.getByText(`${N} of ${N} studies`).waitFor({ timeout: 120_000 });
  const listReady = Date.now() - t0;
  const rowsAtTop = await page.locator(".scroller tbody tr:not([aria-hidden])").count();
  const cdp = await context.newCDPSession(page);
  await cdp.send("Performance.enable");
  return { page, cdp, fcpStudies, listReady, rowsAtTop, full: await range(page), filter: page.getByLabel("Filter by name") };
}

/** One round on one build: every speed down the whole list and on the short one, the idle page. */
async function round(b, frames) {
  const { page, cdp, full, filter } = b;
  await page.bringToFront();
  const out = {};
  for (const step of SPEEDS) {
    await filter.fill("");
    await page.getByText(`${N} of ${N} studies`).waitFor();
    await range(page);
    await page.waitForTimeout(200);
    const down = Array.from({ length: frames }, (_, i) => Math.min(full, (i + 1) * step));
    out[`scroll_${step}`] = await measured(page, cdp, down);
    if (down.at(-1) === full) {
      const lastRow = await page.locator(".scroller tbody tr:not([aria-hidden])").last().textContent();
      if (!lastRow.includes("bench study 0000")) throw new Error(`the list did not reach its end: ${lastRow}`);
    }
    if (step === SPEEDS[0]) out.idle = await measured(page, cdp, down.map(() => null));
    await filter.fill("bench study 00");
    await page.getByText(`${Math.min(N, 100)} of ${N} studies`).waitFor();
    const short = await range(page);
    await page.waitForTimeout(200);
    out[`tenth_${step}`] = await measured(page, cdp, pingPong(short, frames, step));
  }
  return out;
}

/** The rounds' figures for one measure (``k``) of one build. */
function side(rounds, k) {
  const times = rounds.flatMap((r) => r[k].times);
  const long = rounds.flatMap((r) => r[k].long);
  const per = (m) => median(rounds.map((r) => r[k].per_frame[m]));
  const over = (ms) => times.filter((t) => t > ms).length;
  return {
    frames: times.length, frame_p50_ms: q(times, 0.5), frame_p95_ms: q(times, 0.95), frame_max_ms: Math.max(...times),
    frames_over_16ms: over(FRAME_MS), frames_over_33ms: over(2 * FRAME_MS), frames_over_50ms: over(3 * FRAME_MS),
    long_tasks: long.length, long_task_ms: long.reduce((a, b) => a + b, 0),
    main_thread_cpu_ms_per_frame: per("thread_ms"), script_ms_per_frame: per("script_ms"), style_ms_per_frame: per("style_ms"),
    layout_ms_per_frame: per("layout_ms"), layouts_per_frame: per("layouts"), task_ms_per_frame: per("task_ms"),
    per_round: rounds.map((r) => ({ ...r[k].per_frame, frame_p50_ms: median(r[k].times) })),
  };
}

function summary(rounds) {
  const keys = ["idle", ...SPEEDS.flatMap((s) => [`scroll_${s}`, `tenth_${s}`])];
  const rows = (prefix) => rounds.flatMap((r) => SPEEDS.flatMap((s) => r[`${prefix}_${s}`].rows));
  return {
    ...Object.fromEntries(keys.map((k) => [k, side(rounds, k)])),
    rows_in_dom_scrolling_min: Math.min(...rows("scroll")), rows_in_dom_scrolling_max: Math.max(...rows("scroll")),
    rows_in_dom_tenth_scrolling_max: Math.max(...rows("tenth")),
  };
}

try {
  const page = context.pages()[0] ?? (await context.newPage());
  await page.goto(URL_);
  await page.getByLabel("API key").waitFor();
  const fcpSignin = await fcp(page);
  await page.close();

  const builds = [await studiesPage(URL_)];
  if (AGAINST) builds.push(await studiesPage(AGAINST));
  const frames = Math.ceil(builds[0].full / SPEEDS[0]);
  // BENCH_PROFILE=FILE: a CPU profile of the rounds on this build (open it in Chromium's DevTools)
  if (process.env.BENCH_PROFILE) {
    await builds[0].cdp.send("Profiler.enable");
    await builds[0].cdp.send("Profiler.start");
  }
  // BENCH_TRACE=FILE: a Chromium trace (devtools.timeline) of the rounds on this build, e.g.
  // for the renderer's paint and layout per frame (open it in DevTools' Performance panel)
  if (process.env.BENCH_TRACE) {
    await builds[0].cdp.send("Tracing.start", { categories: "devtools.timeline,disabled-by-default-devtools.timeline", transferMode: "ReturnAsStream" });
  }
  const rounds = builds.map(() => []);
  for (let r = 0; r < ROUNDS; r++) {
    const order = r % 2 ? [...builds.keys()].reverse() : [...builds.keys()];
    for (const i of order) rounds[i].push(await round(builds[i], frames));
  }
  if (process.env.BENCH_PROFILE) {
    const { profile } = await builds[0].cdp.send("Profiler.stop");
    writeFileSync(process.env.BENCH_PROFILE, JSON.stringify(profile));
  }
  if (process.env.BENCH_TRACE) {
    const done = new Promise((ok) => builds[0].cdp.once("Tracing.tracingComplete", ok));
    await builds[0].cdp.send("Tracing.end");
    const { stream } = await done;
    const chunks = [];
    for (;;) {
      const { data, eof, base64Encoded } = await builds[0].cdp.send("IO.read", { handle: stream });
      chunks.push(base64Encoded ? Buffer.from(data, "base64").toString() : data);
      if (eof) break;
    }
    await builds[0].cdp.send("IO.close", { handle: stream });
    writeFileSync(process.env.BENCH_TRACE, chunks.join(""));
  }
  console.log(JSON.stringify({
    fcp_signin_ms: fcpSignin, fcp_studies_ms: builds[0].fcpStudies, list_ready_ms: builds[0].listReady,
    rows_in_dom: builds[0].rowsAtTop, rounds: ROUNDS, frames_per_round: frames, speeds_px_per_frame: SPEEDS,
    ...summary(rounds[0]),
    against: AGAINST ? { rows_in_dom: builds[1].rowsAtTop, ...summary(rounds[1]) } : null,
  }));
} finally {
  await context.close();
}
