// The Discrepancy tab: the workflow's own documents (tests/fixtures/README.md) rendered, and
// the tab against the real API (tests/api-server.ts): a request the API refuses shows the
// API's message beside the field it names.
import { fireEvent, screen, within } from "@testing-library/react";
import { describe, expect, inject, it, vi } from "vitest";
import { setKey } from "../src/api/auth";
import { makeClient, unwrap } from "../src/api/client";
import { num } from "../src/format";
import { type DiscrepancyDoc, detectRows, gapRows } from "../src/model/discrepancy";
import { DiscrepancyResult, DiscrepancyTab, outcomeText } from "../src/pages/study/DiscrepancyTab";
import named from "./fixtures/discrepancy.json";
import agree from "./fixtures/discrepancy_agree.json";
import synthetic from "./fixtures/synthetic_study.json";
import measuredCsv from "./fixtures/discrepancy_measured.csv?raw";
import { wrap } from "./wrap";

// plotly.js itself draws nothing in jsdom (no canvas) and takes seconds to load there; the
// chart's figure is read from what the page hands it
const plotted = vi.hoisted(() => [] as { data: { name: string; y: (number | null)[] }[] }[]);
vi.mock("plotly.js-dist-min", () => ({
  default: { react: (_node: unknown, data: { name: string; y: (number | null)[] }[]) => plotted.push({ data }), purge: () => {} },
}));

vi.mock("../src/api/client", async (orig) => {
  const real = await orig<typeof import("../src/api/client")>();
  return { ...real, api: real.makeClient(inject("apiUrl")) };
});

const api = makeClient(inject("apiUrl"));
const namedDoc = named as unknown as DiscrepancyDoc;
const agreeDoc = agree as unknown as DiscrepancyDoc;


const cells = (table: HTMLElement) =>
  within(table).getAllByRole("row").slice(1).map((r) => within(r).getAllByRole("cell").map((c) => c.textContent));

describe("the discrepancy model", () => {
  it("marks a response significant below 5 % over the responses, as the workflow does", () => {
    const rows = detectRows(namedDoc);
    expect(rows.map((r) => [r.response, r.significant])).toEqual([["chopping_rate", true], ["throwing_cv", false]]);
    expect(rows[0].threshold).toBeCloseTo(0.025);
    // the document's own overall flag agrees with the per-response test
    expect(rows.some((r) => r.significant)).toBe(namedDoc.significant);
    expect(detectRows(agreeDoc).some((r) => r.significant)).toBe(agreeDoc.significant);
  });

  it("pairs each response's gap before with its gap after", () => {
    const g = gapRows(namedDoc);
    expect(g.map((r) => r.response)).toEqual(["chopping_rate", "throwing_cv"]);
    expect(g[0].after!.rmse).toBeLessThan(g[0].before.rmse);
    expect(g[0].ratio).toBeCloseTo(g[0].after!.rmse / g[0].before.rmse, 9);
    expect(gapRows(agreeDoc).every((r) => r.after === null && r.ratio === null)).toBe(true);
  });
});

describe("the discrepancy result", () => {
  it("shows the detect step, the named verdict with its candidates and the gap", async () => {
    wrap(<DiscrepancyResult doc={namedDoc} />);
    const detect = cells(screen.getByRole("table", { name: "Disagreement per response" }));
    expect(detect[0].slice(0, 3)).toEqual(["chopping_rate", "✱ yes", "0.0002"]);
    expect(detect[0][6]).toMatch(/grows with forward_speed/);
    expect(detect[1].slice(0, 2)).toEqual(["throwing_cv", "no"]);
    const verdict = screen.getByTestId("verdict");
    expect(verdict).toHaveTextContent("Verdict: Named");
    expect(verdict).toHaveTextContent("the missing effect is straw_ground");
    expect(verdict).toHaveTextContent(`straw_ground.friction = ${num(namedDoc.calibrated["straw_ground.friction"])}`);
    const cands = cells(screen.getByRole("table", { name: "Candidates, best first" }));
    expect(cands.map((c) => c[0])).toEqual(namedDoc.candidates.map((c) => c.name));
    expect(cands[0][1]).toBe("switch");
    const gap = cells(screen.getByRole("table", { name: "Gap before and after" }));
    const before = namedDoc.gap_before.chopping_rate;
    const after = namedDoc.gap_after!.chopping_rate;
    expect(gap[0]).toEqual([
      "chopping_rate",
      `${num(before.rmse)} ± ${num(before.rmse_se, 2)}`,
      `${num(after.rmse)} ± ${num(after.rmse_se, 2)}`,
      num(namedDoc.gap_ratio!.chopping_rate, 3),
      num(before.noise_floor),
    ]);
    expect(screen.getByText(/On the 4 held-out settings/)).toBeInTheDocument();
    // the gap chart: RMSE before and after per response, and the noise floor
    await vi.waitFor(() => expect(plotted.length).toBeGreaterThan(0), { timeout: 10_000 });
    const fig = Object.fromEntries(plotted.at(-1)!.data.map((t) => [t.name, t.y]));
    expect(fig.before).toEqual([before.rmse, namedDoc.gap_before.throwing_cv.rmse]);
    expect(fig.after).toEqual([after.rmse, namedDoc.gap_after!.throwing_cv.rmse]);
    expect(fig["noise floor"]).toEqual([before.noise_floor, namedDoc.gap_before.throwing_cv.noise_floor]);
  });

  it("states the systematic gap's shrink with its 95 % interval, as the HTML report does", () => {
    const g = namedDoc.gap_standardised!;
    expect(g.shrink).not.toBeNull();
    expect(g.shrink_interval.high).not.toBeNull();
    const { unmount } = wrap(<DiscrepancyResult doc={namedDoc} />);
    expect(screen.getByTestId("shrink")).toHaveTextContent(
      `Systematic gap (in noise units) after / before: ${num(g.shrink, 3)}; 95 % interval ` +
        `${num(g.shrink_interval.low, 3)} to ${num(g.shrink_interval.high, 3)}.`,
    );
    unmount();
    // no gap before beyond noise: no ratio, and the interval's high end unbounded (the
    // workflow writes null for both, docs/contract.md)
    const none: DiscrepancyDoc = {
      ...namedDoc,
      gap_standardised: {
        before: { ...g.before, excess: 0, chi2: g.before.n - 1 },
        after: g.after,
        shrink: null,
        shrink_interval: { level: 0.95, low: 0, high: null },
      },
    };
    wrap(<DiscrepancyResult doc={none} />);
    const text = screen.getByTestId("shrink");
    expect(text).toHaveTextContent("after / before: none (no systematic gap before)");
    expect(text).toHaveTextContent("95 % interval 0 to unbounded (the gap before is not shown beyond noise).");
    expect(text).not.toHaveTextContent(/–/);
  });

  it("says so when the simulation agrees: verdict none, no gap after", () => {
    wrap(<DiscrepancyResult doc={agreeDoc} />);
    expect(screen.getByText(/No significant disagreement/)).toBeInTheDocument();
    expect(screen.getByTestId("verdict")).toHaveTextContent("Verdict: None");
    expect(screen.getByTestId("verdict")).toHaveTextContent("the simulation agrees with the measurements");
    expect(screen.getByText("No candidates (nothing disagrees).")).toBeInTheDocument();
    const gap = cells(screen.getByRole("table", { name: "Gap before and after" }));
    expect(gap.map((r) => r[2])).toEqual(["–", "–"]);
  });
});

describe("the discrepancy tab against the API", () => {
  it("shows the API's refusal beside the measured-data field", async () => {
    setKey(inject("apiKey"));
    const doc = { ...synthetic, name: "vitest synthetic" };
    const study = unwrap(await api.POST("/studies", { body: doc as never }));
    wrap(<DiscrepancyTab study={study} />);
    expect(await screen.findByText("No investigation yet.", {}, { timeout: 10_000 })).toBeInTheDocument();
    fireEvent.click(screen.getByRole("button", { name: "Start investigation" }));
    const err = await screen.findByRole("alert", {}, { timeout: 10_000 });
    expect(err.id).toBe("disc-measured-error");
    expect(err).toHaveTextContent("the study has no such measured data");
    // the form refuses what the API's DiscrepancyIn would (seeds 1-64), beside the field,
    // without asking: the API's earlier answer goes with the change
    fireEvent.change(screen.getByLabelText("Seeds per setting"), { target: { value: "0" } });
    expect(screen.getByRole("alert")).toHaveAttribute("id", "disc-seeds-error");
    expect(screen.getByRole("alert")).toHaveTextContent("must be a whole number from 1 to 64");
    fireEvent.change(screen.getByLabelText("Settings held out"), { target: { value: "2.5" } });
    expect(document.getElementById("disc-holdout-error")).toHaveTextContent("must be a whole number from 0 to 10000");
    const asked = await api.GET("/studies/{study_id}/discrepancies", { params: { path: { study_id: study.id } } }).then(unwrap);
    fireEvent.click(screen.getByRole("button", { name: "Start investigation" }));
    expect(document.getElementById("disc-seeds-error")).toBeInTheDocument();
    expect((await api.GET("/studies/{study_id}/discrepancies", { params: { path: { study_id: study.id } } }).then(unwrap)).total).toBe(asked.total);
    // and the API's own message when it is the API that refuses: seeds at the API's limit
    // pass the form, a wrong measured set does not pass the API
    fireEvent.change(screen.getByLabelText("Seeds per setting"), { target: { value: "64" } });
    fireEvent.change(screen.getByLabelText("Settings held out"), { target: { value: "" } });
    fireEvent.click(screen.getByRole("button", { name: "Start investigation" }));
    expect((await screen.findByRole("alert", {}, { timeout: 10_000 })).id).toBe("disc-measured-error");
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: study.id } } }));
  });
});

describe("every investigation of the study", () => {
  it("lists them newest first with what each asked; any one can be shown", async () => {
    setKey(inject("apiKey"));
    const study = unwrap(await api.POST("/studies", { body: { ...synthetic, name: "vitest investigations" } as never }));
    const up = await fetch(`${inject("apiUrl")}/studies/${study.id}/measurements`, {
      method: "POST",
      headers: { "X-API-Key": inject("apiKey"), "Content-Type": "text/csv" },
      body: measuredCsv,
    });
    expect(up.status).toBe(201);
    const post = async (body: Record<string, unknown>) =>
      unwrap(await api.POST("/studies/{study_id}/discrepancy", { params: { path: { study_id: study.id } }, body: body as never }));
    const first = await post({ seeds: 2 });
    const second = await post({ seeds: 3, effects: ["straw_ground", "air_drag"] });
    wrap(<DiscrepancyTab study={study} />);
    const table = await screen.findByRole("table", { name: /Every investigation/ }, { timeout: 10_000 });
    // no worker serves this API: both stay queued, and have no report yet
    expect(cells(table).map((r) => [r[0], r[1], r[5], r[6]])).toEqual([
      [String(second.id), "queued", "3", "straw_ground, air_drag"],
      [String(first.id), "queued", "2", "all"],
    ]);
    expect(within(table).queryByRole("button", { name: /Report/ })).toBeNull();
    expect(await screen.findByRole("heading", { name: `Investigation #${second.id} (the latest)` })).toBeInTheDocument();
    fireEvent.click(within(table).getByRole("button", { name: `Show #${first.id}` }));
    expect(await screen.findByRole("heading", { name: `Investigation #${first.id}` })).toBeInTheDocument();
    expect(within(table).getByRole("button", { name: `Show #${first.id}` })).toHaveAttribute("aria-pressed", "true");
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: study.id } } }));
  });

  it("says in words what each concluded", () => {
    const base = { id: 1, state: "done", created_at: "", started_at: null, finished_at: null, effect: null, ambiguous_between: null, reason: null, seeds: 2, holdout: null, effects: null, error: null, runs: {}, report: true };
    expect(outcomeText({ ...base, verdict: "named", effect: "straw_ground" })).toBe("named: straw_ground");
    expect(outcomeText({ ...base, verdict: "ambiguous", ambiguous_between: ["a", "b"] })).toBe("ambiguous: a, b");
    expect(outcomeText({ ...base, verdict: "none", reason: "no_disagreement" })).toMatch(/^none \(.+\)$/);
    expect(outcomeText({ ...base, state: "failed", verdict: null, error: { message: "the study is gone" } })).toBe("failed: the study is gone");
    expect(outcomeText({ ...base, state: "queued", verdict: null, report: false })).toBe("");
  });
});
