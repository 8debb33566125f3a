// The Optimum tab of a study optimised by NSGA-II (the solver's own document, fixtures/
// README.md): the compromise is the optimum shown, and any point of the Pareto front can be
// picked from the list (a click on the plot picks the same way), its setting and predictions
// shown as the document gives them.
import { fireEvent, screen, within } from "@testing-library/react";
import { describe, expect, inject, it, vi } from "vitest";
import { setKey } from "../src/api/auth";
import type { StudyOut } from "../src/api/client";
import { num } from "../src/format";
import { optimizerChange, optimizerForm } from "../src/model/optimizer";
import { OptimumTab } from "../src/pages/study/OptimumTab";
import type { AnalysisQuery } from "../src/pages/study/useAnalysis";
import nsga2 from "./fixtures/reference_nsga2.json";
import { wrap } from "./wrap";

vi.mock("../src/api/client", async (orig) => {
  const real = await orig<typeof import("../src/api/client")>();
  return { ...real, api: real.makeClient(inject("apiUrl")) };
});


// the reference study (examples/reference_study.yaml) as the tab reads it
const study = {
  id: 2_000_000_000, // no such study: the confirmation part says so, the rest is the document's
  state: "done",
  document: {
    factors: [
      { name: "rotor_speed", low: 1800, high: 2200, unit: "rpm" },
      { name: "forward_speed", low: 0.8, high: 1.2, unit: "m/s" },
      { name: "clearance", low: 8, high: 12, unit: "cm" },
    ],
    responses: [
      { name: "chopping_rate", goal: "maximize", lower: 84.91, upper: 98.93, importance: 5 },
      { name: "throwing_cv", goal: "minimize", lower: 8.71, upper: 10.98, importance: 3 },
    ],
  },
} as unknown as StudyOut;
/** The row of ``table`` whose first cell is ``name``. */
function rowOf(table: HTMLElement, name: string): HTMLElement {
  const row = within(table).getAllByRole("row").find((r) => r.querySelector("td")?.textContent === name);
  if (!row) throw new Error(`no row ${name} in ${table.getAttribute("aria-label")}`);
  return row;
}

const analysis = { data: { status: "ok", result: nsga2 }, error: null, isLoading: false } as unknown as AnalysisQuery;

describe("the NSGA-II optimum", () => {
  it("shows the compromise and lets any Pareto point be picked", async () => {
    setKey(inject("apiKey"));
    wrap(<OptimumTab study={study} analysis={analysis} />);
    expect(screen.getByText(`${nsga2.pareto.length} points found by NSGA-II`, { exact: false })).toBeInTheDocument();
    const optimum = screen.getByTestId("optimum");
    for (const [f, v] of Object.entries(nsga2.optimum.factors)) {
      expect(rowOf(optimum, f)).toHaveTextContent(num(v, 5));
    }
    const pick = screen.getByLabelText("Pareto point");
    expect(within(pick).getAllByRole("option")).toHaveLength(nsga2.pareto.length + 1);
    expect(screen.queryByRole("table", { name: /^Pareto point/ })).toBeNull();
    fireEvent.change(pick, { target: { value: "2" } });
    const table = screen.getByRole("table", { name: "Pareto point 3" });
    const point = nsga2.pareto[2];
    for (const [k, v] of [...Object.entries(point.factors), ...Object.entries(point.predictions)]) {
      expect(rowOf(table, k)).toHaveTextContent(num(v, 5));
    }
    fireEvent.change(pick, { target: { value: "" } });
    expect(screen.queryByRole("table", { name: /^Pareto point/ })).toBeNull();
  });
});

describe("the optimizer, chosen on the tab", () => {
  const chosen = { ...study, document: { ...study.document, optimizer: { method: "nsga2", population: 60, generations: 120, compromise: "knee", starts: 20 } } } as unknown as StudyOut;

  it("starts from the document's settings and checks them as the API will", () => {
    setKey(inject("apiKey"));
    wrap(<OptimumTab study={chosen} analysis={analysis} />);
    const button = screen.getByRole("button", { name: "Re-optimise with these criteria" });
    expect(screen.getByLabelText("Method")).toHaveValue("nsga2");
    expect(screen.getByLabelText("Compromise")).toHaveValue("knee");
    expect(button).toBeDisabled(); // nothing changed yet
    const population = screen.getByLabelText("Population");
    expect(population).toHaveValue("60");
    fireEvent.change(population, { target: { value: "4" } });
    expect(population).toHaveAccessibleDescription("a whole number from 8 to 2000");
    expect(button).toBeDisabled();
    fireEvent.change(population, { target: { value: "16" } });
    expect(population).not.toHaveAccessibleDescription();
    expect(button).toBeEnabled();
    // desirability has no population or generations to set
    fireEvent.change(screen.getByLabelText("Method"), { target: { value: "desirability" } });
    expect(screen.queryByLabelText("Population")).toBeNull();
  });

  it("sends the method, and NSGA-II's settings only with NSGA-II (a blank one kept)", () => {
    const f = optimizerForm({ method: "nsga2", population: 24, compromise: "asf" });
    expect(f).toEqual({ method: "nsga2", population: "24", generations: "", compromise: "asf" });
    expect(optimizerChange(f)).toEqual({ method: "nsga2", population: 24, compromise: "asf" });
    expect(optimizerChange({ ...f, method: "desirability" })).toEqual({ method: "desirability" });
    expect(optimizerForm(undefined)).toEqual({ method: "desirability", population: "", generations: "", compromise: "pseudo_weights" });
  });
});
