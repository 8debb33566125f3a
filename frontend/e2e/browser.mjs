// What every end-to-end browser run shares (run.mjs, liggghts.mjs): Debian's chromium through
// playwright-core with a fresh profile, the page's console watched for errors, and the checks
// made on every page: a screenshot to E2E_SHOTS, axe-core (no serious or critical violation)
// and a Tab walk (every control reachable). tests/frontend/test_dashboard_e2e.py starts the
// real `demdoe up` and passes E2E_URL, E2E_KEY, E2E_SHOTS and E2E_CHROMIUM.
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { basename, dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const here = dirname(fileURLToPath(import.meta.url));
export const URL_ = process.env.E2E_URL;
export const KEY = process.env.E2E_KEY;
export const SHOTS = process.env.E2E_SHOTS ?? resolve(here, "../../out/dashboard-e2e");
const AXE = resolve(here, "../node_modules/axe-core/axe.min.js");
if (!URL_ || !KEY) throw new Error("E2E_URL and E2E_KEY are needed");

const t0 = Date.now();
export const log = (m) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s] ${m}`);
export function check(cond, message) {
  if (!cond) throw new Error(message);
}

/** Open the browser, hand its page to ``flow``, and close it; a failure is screenshotted
 * (failure-<script>.png) and makes the process exit 1. Errors in the page's console, and any
 * request to an origin other than the API's, fail the run. */
export async function withPage(flow) {
  // a fresh profile every run (playwright passes it as --user-data-dir)
  const context = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), "demdoe-chromium-")), {
    executablePath: process.env.E2E_CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1400, height: 1000 },
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"],
  });
  await context.grantPermissions(["clipboard-read", "clipboard-write"], { origin: URL_ });
  const page = context.pages()[0] ?? (await context.newPage());
  const consoleErrors = [];
  page.on("pageerror", (e) => consoleErrors.push(String(e)));
  // an HTTP error the page handles (the wrong key's 401, a 422 shown beside its field, "no
  // analysis yet" 404) is logged by the browser as a failed resource; anything else is a bug
  page.on("console", (m) => m.type() === "error" && !m.text().startsWith("Failed to load resource") && consoleErrors.push(m.text()));
  // every asset is in the bundle and every call goes to the API: nothing from another origin
  const origin = new URL(URL_).origin;
  const foreign = [];
  context.on("request", (r) => {
    const u = r.url();
    if (!/^(data|blob):/.test(u) && new URL(u).origin !== origin) foreign.push(u);
  });
  const b = browserChecks(page);
  try {
    await flow(page, b);
    check(consoleErrors.length === 0, `errors in the page's console: ${consoleErrors.join(" | ")}`);
    check(foreign.length === 0, `requests to other origins (no CDN, nothing fetched from outside): ${foreign.slice(0, 10).join(" | ")}`);
    log("no errors in the console, no request to another origin");
  } catch (err) {
    await b.shot(`failure-${basename(process.argv[1] ?? "e2e", ".mjs")}`).catch(() => {});
    console.error(err);
    process.exitCode = 1;
  } finally {
    await context.close();
  }
}

function browserChecks(page) {
  async function axe(name) {
    await page.addScriptTag({ path: AXE });
    const result = await page.evaluate(async () => {
      const r = await window.axe.run(document, { resultTypes: ["violations"] });
      return r.violations.map((v) => ({ id: v.id, impact: v.impact, help: v.help, nodes: v.nodes.slice(0, 3).map((n) => n.target.join(" ")) }));
    });
    const bad = result.filter((v) => v.impact === "serious" || v.impact === "critical");
    check(bad.length === 0, `axe on ${name}: ${JSON.stringify(bad, null, 1)}`);
    log(`axe ${name}: no serious or critical violations (${result.length} minor)`);
  }

  /** Tab through the page; every visible, enabled control must take the focus once. */
  async function keyboard(name, limit = 800) {
    await page.evaluate(() => {
      document.querySelectorAll("[data-kbd]").forEach((e) => e.removeAttribute("data-kbd"));
      const sel = "a[href], button, input, select, textarea, [tabindex]:not([tabindex='-1'])";
      let i = 0;
      for (const e of document.querySelectorAll(sel)) {
        const r = e.getBoundingClientRect();
        const style = getComputedStyle(e);
        if (e.disabled || r.width === 0 || r.height === 0 || style.visibility === "hidden") continue;
        if (e.closest(".js-plotly-plot") || e.closest("[aria-hidden='true']")) continue; // Plotly's own toolbar
        if (e.matches("input[type='radio']")) continue;
        e.setAttribute("data-kbd", String(i++));
      }
      document.body.focus();
    });
    const total = await page.evaluate(() => document.querySelectorAll("[data-kbd]").length);
    const seen = new Set();
    for (let i = 0; i < limit && seen.size < total; i++) {
      await page.keyboard.press("Tab");
      const k = await page.evaluate(() => document.activeElement?.getAttribute("data-kbd") ?? null);
      if (k !== null) seen.add(k);
    }
    const missed = await page.evaluate((s) => [...document.querySelectorAll("[data-kbd]")].filter((e) => !s.includes(e.getAttribute("data-kbd"))).map((e) => e.outerHTML.slice(0, 120)), [...seen]);
    check(missed.length === 0, `keyboard on ${name}: not reachable by Tab: ${missed.join(" | ")}`);
    log(`keyboard ${name}: all ${total} controls reachable by Tab`);
  }

  async function shot(name) {
    await page.screenshot({ path: join(SHOTS, `${name}.png`), fullPage: true });
  }

  /** A page's checks: its screenshot, axe-core and (unless ``keys`` is false) the Tab walk. */
  async function visit(name, { keys = true } = {}) {
    await shot(name);
    await axe(name);
    if (keys) await keyboard(name);
  }

  /** A REST call from the page, with the run's key (for set-up the flow does not click). */
  async function api(method, path, body) {
    return page.evaluate(
      async ([m, p, bd, key]) => {
        const res = await fetch(p, { method: m, headers: { "X-API-Key": key, "Content-Type": "application/json" }, body: bd ? JSON.stringify(bd) : undefined });
        return { status: res.status, body: res.status === 204 ? null : await res.json() };
      },
      [method, path, body, KEY],
    );
  }

  /** Sign in through the sign-in page with the run's key. */
  async function signIn() {
    await page.goto(URL_);
    await page.getByLabel("API key").fill(KEY);
    await page.getByRole("button", { name: "Sign in" }).click();
    await page.getByRole("heading", { name: "Studies" }).waitFor();
    log("signed in");
  }

  return { axe, keyboard, shot, visit, api, signIn };
}
