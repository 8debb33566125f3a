// One smoke LIGGGHTS study watched to its end in Debian's chromium, against the same real
// `demdoe up` as run.mjs (tests/frontend/test_dashboard_e2e.py): the worker runs our LIGGGHTS
// build. The study is the smallest the API takes on the liggghts backend: one factor at two
// levels, no centre point, so 2 runs (one each on the worker's two slots), a linear model.
// Its page follows the runs live from the server-sent events to done, then the runs table
// shows each run completed with its duration and its DEM responses, a run's files download,
// and the analysis is shown (axe and the Tab walk on both pages).
import { readFileSync } from "node:fs";
import { URL_, check, log, withPage } from "./browser.mjs";

const DOCUMENT = {
  name: "e2e LIGGGHTS smoke",
  factors: [{ name: "rotor_speed", low: 1800, high: 2200, unit: "rpm" }],
  design: { type: "full_factorial", levels: 2, center_points: 0, seed: 5 },
  responses: [
    { name: "chopping_rate", unit: "%", goal: "maximize" },
    { name: "power_mean", unit: "W", goal: "minimize" },
  ],
  model: { order: "linear" },
  simulation: {
    backend: "liggghts",
    fidelity: "smoke",
    responses: { chopping_rate: "chopping_rate_pct", power_mean: "power_mean_w" },
    run: { forward_speed_m_s: 1.0, clearance_cm: 10 },
  },
};
const RUNS = 2;
/** LIGGGHTS at smoke: some 10-60 s a run alone, minutes on the loaded 2-core machine. */
const STUDY_TIMEOUT_MS = Number(process.env.E2E_LIGGGHTS_TIMEOUT_MS ?? 540_000);

await withPage(async (page, { visit, api, signIn }) => {
  await signIn();
  const created = await api("POST", "/studies", DOCUMENT);
  check(created.status === 201 && created.body.n_runs === RUNS, `LIGGGHTS study: ${JSON.stringify(created)}`);
  const id = created.body.id;
  log(`LIGGGHTS study ${id} created: ${RUNS} runs at smoke fidelity`);

  await page.goto(`${URL_}/#/studies/${id}/runs`);
  const runs = page.getByRole("table", { name: "Runs" });
  // followed live: a run is seen running in the table, then every run completed, no reload
  await runs.locator("tbody tr").filter({ hasText: "running" }).first().waitFor({ timeout: 120_000 });
  log("a LIGGGHTS run is running (seen in the runs table)");
  await page.getByTestId("study-state").getByText("done").waitFor({ timeout: STUDY_TIMEOUT_MS });
  log(`study ${id} done`);
  const rows = runs.locator("tbody tr");
  await rows.filter({ hasText: "completed" }).nth(RUNS - 1).waitFor();
  check((await rows.count()) === RUNS, `runs listed: ${await rows.count()}`);
  // each row: its state, a duration (the table shows "–" for none) and the DEM's power (> 0 W)
  const headers = await runs.locator("thead th").allTextContents();
  const col = (name) => headers.findIndex((h) => h.startsWith(name));
  const [iState, iDuration, iPower] = [col("State"), col("Duration"), col("power_mean")];
  check(iState >= 0 && iDuration >= 0 && iPower >= 0, `runs table columns: ${headers.join(" | ")}`);
  const cells = await rows.evaluateAll((trs) => trs.map((tr) => [...tr.querySelectorAll("td")].map((td) => td.textContent.trim())));
  for (const c of cells) {
    check(c[iState] === "completed", `run state: ${c.join(" | ")}`);
    check(/\d/.test(c[iDuration]), `run duration: ${c.join(" | ")}`);
    check(Number(c[iPower].replace(/[^0-9.eE+-]/g, "")) > 0, `run power_mean: ${c.join(" | ")}`);
  }
  log(`runs table: ${cells.map((c) => `${c[iState]} in ${c[iDuration]}, power ${c[iPower]} W`).join("; ")}`);
  await visit("study-liggghts");
  // a run's files, downloaded: the zip holds LIGGGHTS' own log and the run's result
  const [zip] = await Promise.all([page.waitForEvent("download"), runs.getByRole("button", { name: "Download run 1's files" }).click()]);
  const bytes = readFileSync(await zip.path());
  check(bytes.subarray(0, 2).toString() === "PK" && bytes.includes("log.liggghts") && bytes.includes("result.json"), `run 1's zip: ${bytes.length} bytes`);
  log(`run 1's files downloaded: ${zip.suggestedFilename()}, ${bytes.length} bytes with log.liggghts and result.json`);

  // the analysis of the DEM's responses, as the API gives it
  await page.getByRole("link", { name: "Analysis" }).click();
  await page.getByRole("heading", { name: "ANOVA" }).first().waitFor({ timeout: 60_000 });
  // two runs for two coefficients: the API warns that the fit is exact, and the tab says so
  const analysis = await api("GET", `/studies/${id}/analysis`);
  check(analysis.status === 200, `analysis: ${JSON.stringify(analysis).slice(0, 300)}`);
  const warned = analysis.body.result.responses.chopping_rate.warnings.map((w) => w.message);
  check(warned.some((w) => w.includes("no residual degrees of freedom")), `the API's warnings: ${warned.join(" | ")}`);
  const shown = await page.getByRole("list", { name: "Warnings" }).first().locator("li").allTextContents();
  check(warned.every((w) => shown.includes(w)), `warnings shown: ${shown.join(" | ")}`);
  // every diagnostics plot drawn by Plotly before the screenshot
  await page.waitForFunction(() => document.querySelectorAll("figure.plot .main-svg").length >= document.querySelectorAll("figure.plot").length, null, { timeout: 60_000 });
  log(`its analysis is shown, with the API's ${warned.length} warnings on chopping_rate`);
  await visit("analysis-liggghts"); // the Tab walk too: the surrogate run skips it there
});
