// End-to-end run of the dashboard in Debian's chromium (playwright-core), against a real
// `demdoe up` (tests/frontend/test_dashboard_e2e.py starts it and passes E2E_URL/E2E_KEY):
// a surrogate study from the form to its optimum, a discrepancy, schedules, keys. Every page
// is screenshotted to E2E_SHOTS, checked with axe-core (no serious or critical violation)
// and walked with the Tab key (every control reachable): browser.mjs.
import { mkdtempSync, readFileSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { KEY, URL_, check, log, withPage } from "./browser.mjs";

const here = dirname(fileURLToPath(import.meta.url));

async function optimumFactors(page) {
  const table = page.getByTestId("optimum");
  await table.waitFor({ timeout: 60_000 });
  const rows = await table.locator("tbody tr").allTextContents();
  return rows.filter((r) => r.includes("factor")).join(" | ");
}

const SURROGATE = {
  models: {
    chopping_rate: { Intercept: 96.6, A: 1.5, B: -1.8, C: -0.9, AB: 0.4, AC: 0.2, BC: -0.3, "A^2": -3.1, "B^2": -2.0, "C^2": -1.2 },
    throwing_cv: { Intercept: 10.4, A: -0.2, B: 0.3, C: 0.25, AB: 0.05, AC: -0.04, BC: 0.02, "A^2": 0.1, "B^2": -0.2, "C^2": 0.15 },
  },
  noise_sd: { chopping_rate: 0.3, throwing_cv: 0.05 },
  seed: 7,
  cost_s: 0.05,
};

await withPage(async (page, { shot, visit, api }) => {
  // --- sign in ----------------------------------------------------------------------------
  await page.goto(URL_);
  await page.getByLabel("API key").waitFor();
  await visit("signin");
  await page.getByLabel("API key").fill("ddk_wrong_key");
  await page.getByRole("button", { name: "Sign in" }).click();
  await page.getByText("That API key was not accepted.").waitFor();
  await shot("signin-wrong-key");
  log("a wrong key is refused with a message");
  await page.getByLabel("API key").fill(KEY);
  await page.getByRole("button", { name: "Sign in" }).click();
  await page.getByRole("heading", { name: "Studies" }).waitFor();
  log("signed in");

  // --- new study -----------------------------------------------------------------------------
  await page.getByRole("link", { name: "New study" }).click();
  await page.getByLabel("Name", { exact: true }).fill("e2e surrogate chopper");
  const factors = [["rotor_speed", "rpm", "1800", "2200"], ["forward_speed", "m/s", "0.8", "1.2"], ["clearance", "<i>cm</i>", "8", "12"]];
  // a unit in markup: shown as typed everywhere, Plotly's axis titles too (never as italics)
  for (const [i, [n, u, lo, hi]] of factors.entries()) {
    await page.locator(`#f-factors-${i}-name`).fill(n);
    await page.locator(`#f-factors-${i}-unit`).fill(u);
    await page.locator(`#f-factors-${i}-low`).fill(lo);
    await page.locator(`#f-factors-${i}-high`).fill(hi);
  }
  // the form checks high > low before asking the API, and says so beside the field
  await page.locator("#f-factors-0-high").fill("1700");
  await page.locator("#f-factors-0-high-error").getByText("must be greater than low").waitFor();
  await page.locator("#f-factors-0-high").fill("2200");
  await page.locator("#f-design-center_points").fill("5");
  await page.getByRole("button", { name: "Add response" }).click();
  const responses = [["chopping_rate", "%", "maximize", "84.91", "98.93", "5"], ["throwing_cv", "%", "minimize", "8.71", "10.98", "3"]];
  for (const [i, [n, u, goal, lo, hi, imp]] of responses.entries()) {
    await page.locator(`#f-responses-${i}-name`).fill(n);
    await page.locator(`#f-responses-${i}-unit`).fill(u);
    await page.locator(`#f-responses-${i}-goal`).selectOption(goal);
    await page.locator(`#f-responses-${i}-lower`).fill(lo);
    await page.locator(`#f-responses-${i}-upper`).fill(hi);
    await page.locator(`#f-responses-${i}-importance`).selectOption(imp);
  }
  await page.locator("#f-simulation-backend").selectOption("surrogate");
  // an error only the API finds: its {field, message} appears beside the field it names
  await page.locator("#f-simulation").fill(JSON.stringify({ ...SURROGATE, modelz: 1 }));
  await page.locator("#f-simulation-error").waitFor({ timeout: 15_000 });
  const apiMessage = await page.locator("#f-simulation-error").textContent();
  log(`the API's 422 beside the surrogate field: ${apiMessage}`);
  await page.locator("#f-simulation").fill(JSON.stringify(SURROGATE, null, 1));
  await page.getByText("17 runs", { exact: true }).waitFor({ timeout: 15_000 });
  const quality = page.getByRole("table", { name: "Design quality" });
  const dEff = (await quality.getByRole("row", { name: /^D-efficiency/ }).textContent()) ?? "";
  check(/^D-efficiency\d+(\.\d+)? %$/.test(dEff), `design quality: ${dEff}`);
  log(`run sheet previewed by the API: 17 runs, D-efficiency ${dEff.slice("D-efficiency".length)}`);
  await visit("new-study");
  // the study page's first event stream is cut after its first events (answered from what
  // the API has so far, then closed): the page must open it again with Last-Event-ID, in
  // Chromium's own fetch, and follow the study live from there (later streams go through)
  const streams = [];
  let cutAfter = null;
  await page.route(/\/studies\/\d+\/events/, async (route) => {
    const asked = route.request().headers()["last-event-id"] ?? null;
    streams.push(asked);
    if (streams.length > 1) return route.continue();
    const sep = route.request().url().includes("?") ? "&" : "?";
    for (const end = Date.now() + 10_000; ; await new Promise((r) => setTimeout(r, 250))) {
      const res = await route.fetch({ url: `${route.request().url()}${sep}follow=false` });
      const blocks = (await res.text()).split("\n\n").filter((b) => /^id: \d+/m.test(b));
      if (blocks.length > 0 || Date.now() > end) {
        const kept = blocks.slice(0, 2);
        cutAfter = kept.length ? /^id: (\d+)/m.exec(kept[kept.length - 1])[1] : null;
        return route.fulfill({ status: 200, headers: res.headers(), body: kept.map((b) => b + "\n\n").join("") });
      }
    }
  });
  await page.getByRole("button", { name: "Start study" }).click();

  // a study on the synthetic backend for the discrepancy tab, run meanwhile (its document
  // and measured CSV are the fixtures of tests/discrepancy.test.tsx, see tests/fixtures/)
  const synthetic = await api("POST", "/studies", { ...JSON.parse(readFileSync(resolve(here, "../tests/fixtures/synthetic_study.json"), "utf8")), name: "e2e synthetic" });
  check(synthetic.status === 201, `synthetic study: ${JSON.stringify(synthetic)}`);

  // --- the study: live progress until done --------------------------------------------------
  await page.getByRole("link", { name: "Runs" }).waitFor();
  const studyUrl = page.url();
  const studyId = Number(/studies\/(\d+)/.exec(studyUrl)[1]);
  await page.getByTestId("study-state").getByText("done").waitFor({ timeout: 90_000 });
  log(`study ${studyId} done (followed live, no reload)`);
  check(cutAfter !== null && streams.length >= 2 && streams[0] === null && streams[1] === cutAfter, `the cut stream resumed after its last event: cut after ${cutAfter}, asked ${JSON.stringify(streams)}`);
  await page.unroute(/\/studies\/\d+\/events/);
  log(`event stream cut after event ${cutAfter} and resumed with Last-Event-ID ${streams[1]} (${streams.length} streams)`);
  await page.getByRole("table", { name: "Runs" }).locator("tbody tr").nth(16).waitFor();
  await visit("study-runs");

  // --- analysis ---------------------------------------------------------------------------
  await page.getByRole("link", { name: "Analysis" }).click();
  await page.getByRole("heading", { name: "ANOVA" }).waitFor({ timeout: 60_000 });
  const significant = await page.getByRole("table", { name: "ANOVA for chopping_rate" }).getByText("✱ significant").count();
  check(significant >= 3, `expected the surrogate's strong terms marked significant, got ${significant}`);
  log(`ANOVA read: ${significant} terms marked significant`);
  for (const h of ["Fit summary", "Fit statistics", "Coefficients", "Equations", "Diagnostics"]) {
    await page.getByRole("heading", { name: h, exact: true }).waitFor();
  }
  const diagnostics = ["Normal plot of residuals", "Residuals vs predicted", "Residuals vs run order", "Predicted vs actual", "Cook's distance", "Box-Cox"];
  const figures = await page.locator("figure.plot figcaption").allTextContents();
  check(diagnostics.every((d) => figures.includes(d)), `diagnostics plots: ${figures.join(" | ")}`);
  // every figure drawn by Plotly, not only laid out
  await page.waitForFunction((n) => document.querySelectorAll("figure.plot .main-svg").length >= n, figures.length, { timeout: 60_000 });
  log(`fit summary, fit statistics, coefficients, equations; ${figures.length} plots drawn: ${figures.join(", ")}`);
  await page.waitForTimeout(500);
  await visit("analysis", { keys: false });

  // --- response surfaces --------------------------------------------------------------------
  await page.getByRole("link", { name: "Response surfaces" }).click();
  await page.locator("#surface-x").selectOption("rotor_speed");
  await page.locator("#surface-y").selectOption("clearance");
  await page.locator("#slider-forward_speed").fill("0.5");
  await page.getByText("forward_speed = 1.1").waitFor();
  const yTitle = page.locator(".plot").nth(1).locator(".g-ytitle");
  await yTitle.waitFor({ timeout: 30_000 });
  const yText = await yTitle.textContent();
  check(yText === "clearance (<i>cm</i>)" && (await yTitle.locator("tspan[style*='italic']").count()) === 0, `the contour's y title: ${yText}`);
  // the 3-D surface's WebGL titles read tags but no entity: given the unit with every tag
  // broken by a zero-width space (plotText3d), never the contour's entities
  const sceneY = await page.locator(".plot").first().locator(".js-plotly-plot").evaluate((gd) => gd.layout.scene.yaxis.title.text);
  check(sceneY === "clearance (<\u200bi>cm<\u200b/i>)", `the surface's y title: ${JSON.stringify(sceneY)}`);
  log(`a unit typed as markup is shown as text: ${yText}`);
  const gl = page.locator(".plot .gl-container canvas, .plot canvas").first();
  await gl.waitFor({ timeout: 30_000 });
  // Plotly's own camera read back each time
  const surfaceGd = page.locator(".plot").first().locator(".js-plotly-plot");
  const eye = () => surfaceGd.evaluate((gd) => ({ ...gd._fullLayout.scene.camera.eye }));
  const polar = (e) => ({ r: Math.hypot(e.x, e.y, e.z), az: (Math.atan2(e.y, e.x) * 180) / Math.PI, el: (Math.asin(e.z / Math.hypot(e.x, e.y, e.z)) * 180) / Math.PI });
  const waitEye = async (was) => {
    for (const end = Date.now() + 10_000; Date.now() < end; await page.waitForTimeout(100)) {
      const now = await eye();
      if (now.x !== was.x || now.y !== was.y || now.z !== was.z) return now;
    }
    return eye();
  };
  // a drag on the scene's canvas turns the camera (what is under the pointer is the canvas)
  const glBox = await page.locator(".plot").first().locator("canvas").first().boundingBox();
  const [cx, cy] = [glBox.x + glBox.width / 2, glBox.y + glBox.height / 2];
  const underPointer = await page.evaluate(([x, y]) => document.elementFromPoint(x, y)?.tagName, [cx, cy]);
  const undragged = await eye();
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  // sideways only: Plotly's turntable then turns about the vertical and keeps the elevation
  // (a drag with a vertical part can leave the view above the keys' 85° limit)
  await page.mouse.move(cx + 80, cy, { steps: 8 });
  await page.mouse.up();
  const dragged = await waitEye(undragged);
  const [d0, d1] = [polar(undragged), polar(dragged)];
  check(Math.abs(((d1.az - d0.az + 540) % 360) - 180) > 5 && Math.abs(d1.el - d0.el) < 1, `a sideways drag turns the surface about the vertical (${underPointer} under the pointer): ${JSON.stringify([d0, d1])}`);
  log(`surface turned by dragging: azimuth ${d0.az.toFixed(0)} -> ${d1.az.toFixed(0)} deg, elevation ${d0.el.toFixed(0)} -> ${d1.el.toFixed(0)} deg`);
  // and by keys alone: a view button focused, Enter and the arrow keys turn the camera from
  // where the drag left it, + zooms in
  await page.getByRole("button", { name: "Turn right", exact: true }).focus();
  await page.keyboard.press("Enter");
  const turned = await waitEye(dragged);
  const [p0, p1] = [polar(dragged), polar(turned)];
  const dAz = ((p1.az - p0.az + 540) % 360) - 180;
  check(Math.abs(dAz - 15) < 0.5 && Math.abs(p1.r - p0.r) < 1e-6 * p0.r && Math.abs(p1.el - Math.max(-85, Math.min(85, p0.el))) < 0.5, `Turn right: ${JSON.stringify([p0, p1])}`);
  await page.keyboard.press("ArrowUp");
  const tiltedEye = await waitEye(turned);
  const tilted = polar(tiltedEye);
  check(Math.abs(tilted.el - Math.min(85, p1.el + 15)) < 0.5, `ArrowUp: ${JSON.stringify([p1, tilted])}`);
  await page.keyboard.press("+");
  const zoomed = polar(await waitEye(tiltedEye));
  check(Math.abs(zoomed.r - 0.8 * tilted.r) < 1e-3 * tilted.r, `+ (zoom in): ${JSON.stringify([tilted, zoomed])}`);
  const status = await page.getByRole("group", { name: /^View of / }).getByRole("status").textContent();
  check(status.startsWith("View: azimuth"), `the view's live region: ${status}`);
  // a slider moved: the figure is drawn again and keeps the camera where the keys left it
  const kept = await eye();
  await page.locator("#slider-forward_speed").fill("0.25");
  await page.getByText("forward_speed = 1.05").waitFor();
  await page.waitForTimeout(500);
  const sliced = polar(await eye());
  check(Math.abs(sliced.r - polar(kept).r) < 1e-6 && Math.abs(sliced.az - polar(kept).az) < 1e-3, `the camera after a slider move: ${JSON.stringify([polar(kept), sliced])}`);
  log(`surface turned by keys: azimuth +${dAz.toFixed(1)}°, elevation ${p1.el.toFixed(1)}° -> ${tilted.el.toFixed(1)}°, distance ${tilted.r.toFixed(3)} -> ${zoomed.r.toFixed(3)}; kept across a slider move (${status})`);
  // the prediction and its 95 % interval at the cursor, on the contour
  const contour = await page.locator(".plot").nth(1).locator(".nsewdrag").first().boundingBox();
  await page.mouse.move(contour.x + contour.width * 0.4, contour.y + contour.height * 0.6);
  const hoverPi = page.locator(".hoverlayer").getByText(/95% PI/).first();
  await hoverPi.waitFor({ timeout: 10_000 });
  const piText = await hoverPi.textContent();
  const [lo, hi] = (/95% PI (\S+) to (\S+)/.exec(piText) ?? []).slice(1).map(Number);
  check(Number.isFinite(lo) && Number.isFinite(hi) && hi > lo, `hover interval: ${piText}`);
  log(`hover at the cursor: ${piText}`);
  await page.waitForTimeout(500);
  await visit("surfaces");

  // --- optimum: change a goal, see it move -------------------------------------------------
  await page.getByRole("link", { name: "Optimum" }).click();
  const before = await optimumFactors(page);
  await page.getByRole("heading", { name: "Desirability contour" }).waitFor();
  await page.locator(".plot .main-svg").first().waitFor({ timeout: 30_000 });
  await visit("optimum");
  await page.locator("#crit-0-goal").selectOption("minimize");
  await page.getByRole("button", { name: "Re-optimise with these criteria" }).click();
  // re-optimised in place (POST /studies/{id}/criteria): the same study, analysed again
  let after = before;
  for (const end = Date.now() + 90_000; after === before && Date.now() < end; ) {
    await page.waitForTimeout(500);
    after = await optimumFactors(page);
  }
  await page.getByTestId("study-state").getByText("done").waitFor({ timeout: 90_000 });
  check(before !== after, `the optimum did not move: ${before}`);
  check(page.url().includes(`/studies/${studyId}/optimum`), `left the study: ${page.url()}`);
  log(`optimum moved, same study, no runs repeated:\n   before ${before}\n   after  ${after}`);
  await shot("optimum-moved");

  // --- NSGA-II: chosen on the tab, its front drawn as the API gives it, a point picked --------
  // a small search (16 x 15) keeps the re-analysis short; both responses minimised now, so
  // their objectives conflict and the front is a real trade-off
  await page.locator("#opt-method").selectOption("nsga2");
  await page.locator("#opt-population").fill("16");
  await page.locator("#opt-generations").fill("15");
  await page.getByRole("button", { name: "Re-optimise with these criteria" }).click();
  const paretoFig = page.locator("figure.plot").filter({ has: page.locator("figcaption").getByText("Pareto front", { exact: true }) });
  await paretoFig.locator(".scatterlayer .trace path.point").first().waitFor({ timeout: 90_000 });
  await page.getByTestId("study-state").getByText("done").waitFor({ timeout: 90_000 });
  const nsga = (await api("GET", `/studies/${studyId}/analysis`)).body.result;
  check(nsga.method === "nsga2" && nsga.pareto?.length >= 3, `the API's NSGA-II analysis: ${nsga.method}, ${nsga.pareto?.length} points`);
  const [ra, rb] = Object.keys(nsga.responses);
  // Plotly's own traces (the graph div's data) and the markers it drew
  const traces = await paretoFig.locator(".js-plotly-plot").evaluate((gd) => gd.data.map((t) => ({ name: t.name, x: [...t.x], y: [...t.y] })));
  const same = (u, v) => Math.abs(u - v) <= 1e-9 * Math.max(1, Math.abs(v));
  const front = traces[0];
  check(front.x.length === nsga.pareto.length && nsga.pareto.every((p, i) => same(front.x[i], p.predictions[ra]) && same(front.y[i], p.predictions[rb])),
    `the plotted front is not the API's: ${JSON.stringify(front)}`);
  const drawn = await paretoFig.locator(".scatterlayer .trace").first().locator("path.point").count();
  check(drawn === nsga.pareto.length, `${drawn} markers drawn for ${nsga.pareto.length} points`);
  const star = traces[1];
  check(star.name === `compromise (${nsga.compromise_rule})` && same(star.x[0], nsga.optimum.predictions[ra].value) && same(star.y[0], nsga.optimum.predictions[rb].value),
    `the compromise marked: ${JSON.stringify(star)} for ${JSON.stringify(nsga.optimum.predictions)}`);
  check((await paretoFig.locator(".scatterlayer .trace").nth(1).locator("path.point").count()) === 1, "the compromise's star is not drawn");
  const optimumRows = await optimumFactors(page);
  check(Object.entries(nsga.optimum.factors).every(([f, v]) => optimumRows.includes(`${f}factor${Number(v.toPrecision(5))}`)), `the optimum table is not the compromise: ${optimumRows}`);
  log(`NSGA-II chosen on the tab: ${nsga.pareto.length} Pareto points plotted as the API gave them, the compromise (${nsga.compromise_rule}) starred and in the optimum table`);
  // a click on the marker farthest from its neighbours (no other within Plotly's pick radius),
  // other than the compromise's (its table would be the optimum's), the plot in view (the
  // mouse works in the viewport's coordinates)
  await paretoFig.scrollIntoViewIfNeeded();
  const centres = await paretoFig.locator(".scatterlayer .trace").first().locator("path.point").evaluateAll((ps) => ps.map((p) => {
    const r = p.getBoundingClientRect();
    return [r.x + r.width / 2, r.y + r.height / 2];
  }));
  const gap = (i) => Math.min(...centres.filter((_, j) => j !== i).map(([x, y]) => Math.hypot(x - centres[i][0], y - centres[i][1])));
  const isCompromise = (i) => same(front.x[i], star.x[0]) && same(front.y[i], star.y[0]);
  const k = centres.map((_, i) => i).filter((i) => !isCompromise(i)).reduce((a, b) => (gap(b) > gap(a) ? b : a));
  await page.mouse.move(centres[k][0], centres[k][1]);
  await page.mouse.click(centres[k][0], centres[k][1]);
  const pickedTable = page.getByRole("table", { name: `Pareto point ${k + 1}` });
  await pickedTable.waitFor({ timeout: 10_000 });
  check((await page.locator("#pareto-pick").inputValue()) === String(k), "the list does not name the clicked point");
  const pickedRows = await pickedTable.locator("tbody tr").evaluateAll((trs) => trs.map((tr) => [...tr.querySelectorAll("td")].map((td) => td.textContent)));
  const shownValue = (name) => Number(pickedRows.find((c) => c[0] === name)?.[2]);
  const point = nsga.pareto[k];
  check([...Object.entries(point.factors), ...Object.entries(point.predictions)].every(([n, v]) => Math.abs(shownValue(n) - v) <= 1e-4 * Math.abs(v)),
    `point ${k + 1}'s table ${JSON.stringify(pickedRows)} is not the API's ${JSON.stringify(point)}`);
  // the picked point ringed on the front
  const ring = (await paretoFig.locator(".js-plotly-plot").evaluate((gd) => gd.data.map((t) => ({ name: t.name, x: [...t.x], y: [...t.y] }))))[2];
  check(ring?.name === `picked: point ${k + 1}` && same(ring.x[0], point.predictions[ra]) && same(ring.y[0], point.predictions[rb]), `the ring: ${JSON.stringify(ring)}`);
  log(`Pareto point ${k + 1} picked by a click on the plot: its setting shown (${Object.entries(point.factors).map(([f, v]) => `${f} ${Number(v.toPrecision(5))}`).join(", ")})`);
  await visit("optimum-pareto", { keys: false });

  // --- measured data ------------------------------------------------------------------------
  await page.goto(`${URL_}/#/studies/${studyId}/measurements`);
  // a CSV the API refuses (no clearance column): the page shows the API's own message, the
  // one it gives the same CSV asked directly
  const tmp = mkdtempSync(join(tmpdir(), "demdoe-e2e-"));
  const badText = "rotor_speed,forward_speed,chopping_rate,throwing_cv\n2000,1.0,95.1,10.2\n";
  const direct = await page.evaluate(async ([p, body, key]) => {
    const res = await fetch(p, { method: "POST", headers: { "X-API-Key": key, "Content-Type": "text/csv" }, body });
    return { status: res.status, body: await res.json() };
  }, [`/studies/${studyId}/measurements`, badText, KEY]);
  check(direct.status === 422 && direct.body.detail?.message, `the bad CSV asked directly: ${JSON.stringify(direct)}`);
  writeFileSync(join(tmp, "bad.csv"), badText);
  await page.locator("#measured-file").setInputFiles(join(tmp, "bad.csv"));
  await page.getByRole("button", { name: "Upload", exact: true }).click();
  const refusal = page.getByRole("alert").filter({ hasText: direct.body.detail.message });
  await refusal.waitFor({ timeout: 15_000 });
  log(`a CSV the API refuses: its message shown, ${(await refusal.textContent()).trim()}`);
  await shot("measurements-refused");
  const csv = join(tmp, "field.csv");
  writeFileSync(csv, "rotor_speed,forward_speed,clearance,chopping_rate,throwing_cv\n2000,1.0,10,95.1,10.2\n2100,1.1,11,96.3,10.0\n1900,0.9,9,93.8,10.6\n");
  await page.locator("#measured-file").setInputFiles(csv);
  await page.getByRole("button", { name: "Upload", exact: true }).click();
  await page.getByText("Stored field.csv: 3 rows.").waitFor();
  // confirmed against the models on the Optimum tab: every measured setting and response,
  // its prediction and interval (the API's, from the solver's confirmation check)
  await page.getByRole("link", { name: "Optimum" }).click();
  const confirmTable = page.getByRole("table", { name: "Measured against predicted" });
  await confirmTable.waitFor({ timeout: 30_000 });
  const confirmRowsText = await confirmTable.locator("tbody tr").allTextContents();
  const summary = (await page.getByTestId("confirmation-summary").textContent()).trim();
  check(confirmRowsText.length === 6 && /^\d of 6 measured means inside their interval/.test(summary), `confirmation: ${summary} | ${confirmRowsText.join(" | ")}`);
  log(`confirmation against measured data: ${summary}`);
  await page.getByRole("heading", { name: "Confirmation against measured data" }).scrollIntoViewIfNeeded();
  // the Tab walk here too: the Pareto point's list and the measured set's are on the tab now
  await visit("optimum-confirmation");
  await page.goto(`${URL_}/#/studies/${studyId}/measurements`);
  log("measured data uploaded");
  await visit("measurements");

  // --- discrepancy: measured data uploaded, an investigation started and read -------------
  await page.goto(`${URL_}/#/studies/${synthetic.body.id}/measurements`);
  await page.locator("#measured-file").setInputFiles(resolve(here, "../tests/fixtures/discrepancy_measured.csv"));
  await page.getByRole("button", { name: "Upload", exact: true }).click();
  await page.getByText("Stored discrepancy_measured.csv: 36 rows.").waitFor();
  await page.getByRole("link", { name: "Discrepancy" }).click();
  await page.getByText("No investigation yet.").waitFor();
  await page.locator("#disc-measurement option", { hasText: "discrepancy_measured.csv (36 rows)" }).waitFor({ state: "attached" });
  await page.locator("#disc-measurement").selectOption({ index: 1 });
  // two candidates and two seeds keep the investigation's runs few (about 200, not 650)
  await page.locator("#disc-seeds").fill("2");
  await page.locator("#disc-holdout").fill("4");
  await page.locator("#disc-effects").fill("straw_ground, air_drag");
  await page.getByRole("button", { name: "Start investigation" }).click();
  // its simulations are runs of the study, in batches, on the workers
  await page.getByTestId("verdict").waitFor({ timeout: 300_000 });
  const state = (await page.getByTestId("discrepancy-state").textContent()).trim();
  check(/done/.test(state) && /its runs: \d+ completed/.test(state), `investigation: ${state}`);
  log(`investigation: ${state}`);
  const verdict = await page.getByTestId("verdict").textContent();
  check(/Verdict: Named/.test(verdict) && verdict.includes("straw_ground"), `verdict: ${verdict}`);
  const detect = await page.getByRole("table", { name: "Disagreement per response" }).locator("tbody tr").allTextContents();
  check(detect.some((r) => r.startsWith("chopping_rate✱ yes")), `detect: ${detect.join(" | ")}`);
  await page.getByRole("table", { name: "Gap before and after" }).waitFor();
  await page.locator(".plot .main-svg").first().waitFor({ timeout: 30_000 });
  log(`discrepancy investigated: ${verdict.trim()}`);
  // listed among the study's investigations, with its report page
  const investigations = page.getByRole("table", { name: /Every investigation/ });
  // the list catches up with the investigation shown (its next poll, or at once when they differ)
  await investigations.locator("tbody tr").filter({ hasText: "named: straw_ground" }).waitFor({ timeout: 15_000 });
  const listed = await investigations.locator("tbody tr").allTextContents();
  check(listed.length === 1 && listed[0].includes("named: straw_ground"), `investigations: ${listed.join(" | ")}`);
  const [report] = await Promise.all([page.waitForEvent("download"), investigations.getByRole("button", { name: /^Report #\d+ \(HTML\)$/ }).click()]);
  const reportHtml = readFileSync(await report.path(), "utf8");
  check(reportHtml.includes('<section id="discrepancy">') && reportHtml.includes("straw_ground") && reportHtml.includes("<svg"), "the investigation's HTML report");
  log(`its report downloaded: ${report.suggestedFilename()}, ${reportHtml.length} characters`);
  await visit("discrepancy");

  // --- a failed run: its reason and log tail in the runs table, retried from there ----------
  // failures are drawn per run and attempt from the surrogate's seed (7): at 0.12 runs 9 and 13
  // fail their first attempt (two: the failure-rate limit stops a study at three) and pass
  // their second
  const flaky = await api("POST", `/studies/${studyId}/clone`, { changes: { simulation: { fail_probability: 0.12 } }, name: "e2e flaky study" });
  check(flaky.status === 201, `flaky clone: ${JSON.stringify(flaky)}`);
  await page.goto(`${URL_}/#/studies/${flaky.body.id}/runs`);
  const flakyRuns = page.getByRole("table", { name: "Runs" });
  const retryButton = flakyRuns.getByRole("button", { name: /^Retry run \d+$/ }).first();
  await retryButton.waitFor({ timeout: 90_000 });
  const failedNo = Number(/(\d+)$/.exec(await retryButton.textContent())[1]);
  const runHeaders = await flakyRuns.locator("thead th").allTextContents();
  const [iAttempts, iRunState, iLog] = ["Attempts", "State", "Log tail"].map((h) => runHeaders.findIndex((t) => t.startsWith(h)));
  const cellsOf = async (n) => (await flakyRuns.locator("tbody tr").evaluateAll((trs) => trs.map((tr) => [...tr.querySelectorAll("td")].map((td) => td.textContent.trim())))).find((c) => c[0] === String(n));
  const failed = await cellsOf(failedNo);
  // a failure the solver calls permanent leaves the run abandoned, a transient one failed
  const ended = ["completed", "failed", "abandoned"];
  check(["failed", "abandoned"].includes(failed[iRunState]) && failed[iAttempts] === "1" && failed[iLog].includes("simulated solver failure"), `failed run ${failedNo}: ${failed.join(" | ")}`);
  await flakyRuns.getByRole("button", { name: `Retry run ${failedNo}`, exact: true }).click();
  // queued again (the API resets its attempts), then run: its second attempt's own log, or done
  const retried = (c) => ended.includes(c[iRunState]) && (c[iRunState] === "completed" || c[iLog].includes("attempt 2"));
  let again = failed;
  for (const end = Date.now() + 90_000; !retried(again) && Date.now() < end; ) {
    await page.waitForTimeout(500);
    again = await cellsOf(failedNo);
  }
  check(retried(again), `run ${failedNo} after its retry: ${again.join(" | ")}`);
  log(`run ${failedNo} ${failed[iRunState]} (its log tail shown), retried from the table: ${again[iRunState]} on its second attempt`);

  // --- cancel a study (a slow one, started through the API) --------------------------------
  const slow = await api("POST", `/studies/${studyId}/clone`, { changes: { simulation: { cost_s: 20 } }, name: "e2e slow study" });
  check(slow.status === 201, `clone: ${JSON.stringify(slow)}`);
  await page.goto(`${URL_}/#/studies`);
  const row = page.getByRole("row").filter({ hasText: "e2e slow study" });
  await row.getByRole("button", { name: "Cancel" }).click();
  await row.getByRole("button", { name: "Yes, cancel" }).click();
  await row.getByText("cancelled", { exact: true }).waitFor({ timeout: 15_000 });
  // its progress honest: the bar is the share of runs completed, the cancelled ones named.
  // A run that was running when the study was cancelled settles a moment later, and the list
  // shows what its last poll read: row and API are compared until they agree (40 s at most).
  const bar = row.getByRole("progressbar");
  let cancelledStudy, doneShare, rowAgrees = false;
  for (const end = Date.now() + 40_000; !rowAgrees && Date.now() < end; ) {
    cancelledStudy = (await api("GET", `/studies/${slow.body.id}`)).body;
    doneShare = Math.floor((100 * (cancelledStudy.progress.counts.completed ?? 0)) / cancelledStudy.n_runs);
    const text = await row.textContent();
    rowAgrees = Number(await bar.getAttribute("value")) === doneShare && text.includes(`${cancelledStudy.progress.counts.cancelled} cancelled`) && text.includes("none (cancelled)");
    if (!rowAgrees) await page.waitForTimeout(500);
  }
  check(rowAgrees, `the cancelled study's row: bar ${await bar.getAttribute("value")} for ${JSON.stringify(cancelledStudy.progress)}: ${await row.textContent()}`);
  log(`a running study cancelled from the list: bar ${doneShare}% (the API's settled share ${cancelledStudy.progress.percent_done}%), ${cancelledStudy.progress.counts.cancelled} cancelled named, ETA none (cancelled)`);
  await visit("studies");
  // filtered by name; the cancelled study deleted from the list (asked twice); one cloned
  await page.getByLabel("Filter by name").fill("slow");
  await page.getByText(/^1 of \d+ studies$/).waitFor();
  check((await page.getByRole("row").filter({ hasText: "e2e surrogate chopper" }).count()) === 0, "the filter left another study listed");
  await row.getByRole("button", { name: "Delete" }).click();
  await row.getByRole("button", { name: "Yes, delete" }).click();
  await page.getByText(/^0 of \d+ studies$/).waitFor({ timeout: 15_000 });
  const gone = await api("GET", `/studies/${slow.body.id}`);
  check(gone.status === 404, `the deleted study: ${JSON.stringify(gone)}`);
  await page.getByLabel("Filter by name").fill("");
  await page.getByRole("row").filter({ hasText: "e2e surrogate chopper" }).getByRole("button", { name: "Clone" }).click();
  await page.waitForURL((u) => /#\/studies\/\d+\/runs$/.test(u.hash) && !u.hash.startsWith(`#/studies/${studyId}/`));
  await page.getByRole("heading", { name: /e2e surrogate chopper/ }).waitFor();
  log(`filtered the list, deleted the cancelled study (404 since), cloned a study: ${page.url()}`);

  // --- schedules: made from the form, the cron previewed as typed ------------------------------
  await page.goto(`${URL_}/#/new?from=${studyId}`);
  await page.waitForFunction(() => document.querySelector("#f-name")?.value.endsWith("(copy)"));
  await page.getByLabel("Start on a schedule instead of now").check();
  await page.locator("#f-schedule-name").fill("nightly e2e");
  await page.locator("#f-schedule-cron").fill("0 0 30 2 *");
  await page.locator("#f-cron-error").getByText("never fires").waitFor({ timeout: 15_000 });
  await page.locator("#f-schedule-cron").fill("0 1 * * *");
  await page.locator("#f-schedule-tz").fill("Europe/Berlin");
  const typed = page.getByRole("list", { name: "Next firings of the cron as typed" });
  await typed.getByText("(Europe/Berlin)").first().waitFor({ timeout: 15_000 });
  check((await typed.locator("li").count()) === 5, "five firings previewed");
  log("cron previewed as typed: the API's error beside the field, then five firings");
  await page.getByRole("button", { name: "Create schedule" }).click();
  await page.getByRole("cell", { name: "nightly e2e", exact: true }).waitFor();
  const fires = await page.getByRole("list", { name: "Next firings of nightly e2e" }).locator("time").evaluateAll((ts) => ts.map((t) => t.getAttribute("datetime")));
  check(fires.length === 5 && fires.every((t, i) => i === 0 || Date.parse(t) > Date.parse(fires[i - 1])), `firings: ${fires}`);
  await visit("schedules");

  // --- a lost connection: a banner, then back to normal --------------------------------------
  // the API stops answering (every request refused, as when its process is gone)
  const refuse = (route) => route.abort("connectionrefused");
  await page.route(/\/(studies|schedules)(\/|\?|$)/, refuse);
  await page.getByRole("link", { name: "Studies" }).click();
  await page.getByText("The connection to the API is lost").waitFor({ timeout: 15_000 });
  await page.getByRole("button", { name: "Retry now" }).waitFor();
  await shot("connection-lost");
  await page.unroute(/\/(studies|schedules)(\/|\?|$)/, refuse);
  // asked again at once: "Retry now" (the queries also retry on their own, with back-off, so
  // one of them may answer first and lower the banner before the click)
  const retryNow = page.getByRole("alert").filter({ hasText: "The connection to the API is lost" }).getByRole("button", { name: "Retry now" });
  await retryNow.click({ timeout: 2000 }).catch(() => log("the banner went before Retry now was clicked"));
  await page.getByText("The connection to the API is lost").waitFor({ state: "hidden", timeout: 30_000 });
  await page.getByRole("link", { name: "Schedules" }).click();
  await page.getByRole("cell", { name: "nightly e2e", exact: true }).waitFor();
  log("a lost connection shows a banner; it goes when the API answers again");

  // --- copy as CSV, sign out ------------------------------------------------------------------
  await page.getByRole("button", { name: "Copy as CSV" }).click();
  const clip = await page.evaluate(() => navigator.clipboard.readText());
  check(clip.startsWith("Id,Name,Study,Cron") && clip.includes("nightly e2e"), `clipboard: ${clip.slice(0, 200)}`);

  // --- API keys: create one (its secret shown once), revoke it ---------------------------------
  await page.getByRole("link", { name: "API keys" }).click();
  await page.getByRole("cell", { name: /this tab's key/ }).waitFor();
  await page.getByLabel("Label").fill("e2e ci");
  await page.getByRole("button", { name: "Create key" }).click();
  const secret = await page.getByTestId("new-key").textContent();
  check(/^ddk_[0-9a-f]{12}_/.test(secret), `new key: ${secret}`);
  const keyRow = page.getByRole("row").filter({ hasText: "e2e ci" });
  await keyRow.waitFor();
  check(!(await page.getByRole("table", { name: "API keys" }).textContent()).includes(secret.slice(17)), "a secret in the table");
  await visit("keys");
  const current = page.getByRole("row").filter({ hasText: "this tab's key" });
  await current.getByRole("button", { name: "Revoke" }).click();
  await current.getByText("revoking it signs you out").waitFor();
  await current.getByRole("button", { name: "No" }).click();
  await keyRow.getByRole("button", { name: "Revoke" }).click();
  await keyRow.getByRole("button", { name: "Yes, revoke" }).click();
  await keyRow.getByText(/^revoked/).waitFor();
  log("an API key created (secret shown once) and revoked; the key in use asks first");

  await page.getByRole("button", { name: "Sign out" }).click();
  await page.getByLabel("API key").waitFor();
  log("signed out");
});
