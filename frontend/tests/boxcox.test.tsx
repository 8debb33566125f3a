// The Box-Cox plot's interval for λ: the API gives an end as null when the interval reaches
// past the range of λ the solver searched (solver/rsm/boxcox.py, -3 to 3), and the title
// and the sentence under the plots say so ("below -3 (open)"), never a blank end.
import { render, screen } from "@testing-library/react";
import { describe, expect, it, vi } from "vitest";
import { num } from "../src/format";
import { type AnalysisDoc, type ResponseAnalysis, boxcoxInterval } from "../src/model/analysis";
import { Diagnostics } from "../src/pages/study/AnalysisTab";
import reference from "./fixtures/reference_optimum.json";

// plotly.js draws nothing in jsdom; the figures are read from what the page hands it
type Layout = { title: { text: string }; shapes?: { x0: number; line: { dash?: string } }[] };
const plotted = vi.hoisted(() => [] as Layout[]);
vi.mock("plotly.js-dist-min", () => ({
  default: { react: (_node: unknown, _data: unknown, layout: Layout) => plotted.push(layout), purge: () => {} },
}));

const full = (reference as unknown as AnalysisDoc).responses.chopping_rate as ResponseAnalysis;
const bc = full.boxcox!;

async function boxcoxLayout(): Promise<Layout> {
  await vi.waitFor(() => expect(plotted.some((l) => l.title.text.startsWith("Box-Cox"))).toBe(true), { timeout: 10_000 });
  return plotted.filter((l) => l.title.text.startsWith("Box-Cox")).at(-1)!;
}

describe("the Box-Cox interval", () => {
  it("names both ends open when the API bounds neither (the solver's own document)", async () => {
    // the reference fit: λ's interval reaches past -3 and 3
    expect([bc.ci_low, bc.ci_high]).toEqual([null, null]);
    expect([Math.min(...bc.curve.lambda), Math.max(...bc.curve.lambda)]).toEqual([-3, 3]);
    plotted.length = 0;
    render(<Diagnostics r={full} />);
    const layout = await boxcoxLayout();
    expect(layout.title.text).toBe(`Box-Cox (best λ ${num(bc.best_lambda)}; λ CI: below -3 (open) to above 3 (open))`);
    expect(layout.title.text).not.toMatch(/CI –|– to/);
    // no dashed line for an end that is not there, the current λ drawn
    expect(layout.shapes?.map((s) => s.x0)).toEqual([bc.current_lambda]);
    expect(screen.getByTestId("boxcox-summary")).toHaveTextContent(
      "95% CI for λ below -3 (open) to above 3 (open), current λ 1 (an end marked open: the interval reaches past the λ searched, -3 to 3).",
    );
  });

  it("shows one open end as open and the other as its value, with its line", async () => {
    const oneOpen: ResponseAnalysis = { ...full, boxcox: { ...bc, ci_low: null, ci_high: 2.859 } };
    plotted.length = 0;
    render(<Diagnostics r={oneOpen} />);
    const layout = await boxcoxLayout();
    expect(layout.title.text).toContain("λ CI: below -3 (open) to 2.859)");
    expect(layout.shapes?.map((s) => [s.x0, s.line.dash ?? "solid"])).toEqual([[bc.current_lambda, "solid"], [2.859, "dash"]]);
    expect(boxcoxInterval({ ...bc, ci_low: 0.25, ci_high: null }, num)).toBe("0.25 to above 3 (open)");
    expect(boxcoxInterval({ ...bc, ci_low: 0.25, ci_high: 2.5 }, num)).toBe("0.25 to 2.5");
  });
});
