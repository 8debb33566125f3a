// The residual plots of the Analysis tab draw externally studentised residuals only where the
// analysis defines them: on an exact fit (tests/fixtures/README.md) the API gives null, and
// a raw residual of about 1e-14 must not stand in for it.
import { render, screen } from "@testing-library/react";
import { describe, expect, it, vi } from "vitest";
import { type AnalysisDoc, type ResponseAnalysis, studentisedPoints } from "../src/model/analysis";
import { Diagnostics } from "../src/pages/study/AnalysisTab";
import reference from "./fixtures/reference_optimum.json";
import saturated from "./fixtures/saturated_analysis.json";

// plotly.js draws nothing in jsdom; the figures are read from what the page hands it
type Trace = { x: (number | null)[]; y: (number | null)[]; text?: string[] };
const plotted = vi.hoisted(() => [] as { title: string; data: Trace[] }[]);
vi.mock("plotly.js-dist-min", () => ({
  default: {
    react: (_node: unknown, data: Trace[], layout: { title: { text: string } }) => plotted.push({ title: layout.title.text, data }),
    purge: () => {},
  },
}));

const exact = (saturated as unknown as AnalysisDoc).responses.chopping_rate as ResponseAnalysis;
const full = (reference as unknown as AnalysisDoc).responses.chopping_rate as ResponseAnalysis;

/** The last figure drawn under each title. */
async function figures(count: number): Promise<Record<string, Trace[]>> {
  await vi.waitFor(() => expect(new Set(plotted.map((p) => p.title)).size).toBeGreaterThanOrEqual(count), { timeout: 10_000 });
  return Object.fromEntries(plotted.map((p) => [p.title, p.data]));
}

describe("externally studentised residuals in the diagnostics plots", () => {
  it("are all undefined on an exact fit: no point plotted, the runs named", async () => {
    expect(exact.diagnostics.every((d) => d.studentized_external === null)).toBe(true);
    // what the plots used to show in their place
    expect(exact.diagnostics.some((d) => d.residual !== 0)).toBe(true);
    expect(studentisedPoints(exact.diagnostics)).toEqual({ points: [], undefinedRuns: ["1", "2"] });
    plotted.length = 0;
    const { unmount } = render(<Diagnostics r={exact} />);
    expect(screen.getByTestId("undefined-residuals")).toHaveTextContent("not plotted: runs 1, 2.");
    const fig = await figures(5);
    for (const title of ["Normal plot of residuals", "Residuals vs predicted", "Residuals vs run"]) {
      expect(fig[title][0].x).toEqual([]);
      expect(fig[title][0].y).toEqual([]);
    }
    // the plots that need no studentised residual still show both runs
    expect(fig["Predicted vs actual"][0].x).toEqual(exact.diagnostics.map((d) => d.actual));
    unmount();
  });

  it("are plotted where defined, each at its own run's place, the others left out", async () => {
    expect(studentisedPoints(full.diagnostics).undefinedRuns).toEqual([]);
    // two runs made undefined (as leverage-1 runs are): the rest keep their run order
    const mixed: ResponseAnalysis = {
      ...full,
      diagnostics: full.diagnostics.map((d, i) => (i === 2 || i === 9 ? { ...d, studentized_external: null } : d)),
    };
    const kept = full.diagnostics.filter((_, i) => i !== 2 && i !== 9);
    plotted.length = 0;
    render(<Diagnostics r={mixed} />);
    expect(screen.getByTestId("undefined-residuals")).toHaveTextContent(`not plotted: runs ${full.diagnostics[2].run}, ${full.diagnostics[9].run}.`);
    const fig = await figures(5);
    const t = kept.map((d) => d.studentized_external as number);
    expect(fig["Normal plot of residuals"][0].x).toEqual([...t].sort((a, b) => a - b));
    expect(fig["Normal plot of residuals"][0].y).toHaveLength(15);
    expect(fig["Residuals vs predicted"][0].x).toEqual(kept.map((d) => d.predicted));
    expect(fig["Residuals vs predicted"][0].y).toEqual(t);
    expect(fig["Residuals vs run"][0].x).toEqual(full.diagnostics.map((_, i) => i + 1).filter((i) => i !== 3 && i !== 10));
    expect(fig["Residuals vs run"][0].text).toEqual(kept.map((d) => `run ${d.run}`));
  });
});
