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
import reference from "./fixtures/reference_optimum.json";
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

describe("the NSGA-II optimum and the solutions listed", () => {
  it("say which is the compromise, what the list ranks and how, consistently", () => {
    setKey(inject("apiKey"));
    wrap(<OptimumTab study={study} analysis={analysis} />);
    const opt = nsga2.optimum;
    const sols = nsga2.solutions;
    // the document: the compromise first, then other front points by D; some have a higher D
    expect(sols[0]).toEqual(opt);
    const higher = sols.slice(1).filter((s) => s.desirability > opt.desirability);
    expect(higher.length).toBeGreaterThan(0);
    // the heading names the compromise and its rule, with the compromise's own D
    expect(screen.getByRole("heading", { level: 2, name: `Optimum (NSGA-II compromise, ${nsga2.compromise_rule} rule): desirability D ${num(opt.desirability, 3)}` })).toBeInTheDocument();
    const note = screen.getByTestId("compromise-note");
    expect(note).toHaveTextContent("not the point of highest desirability");
    expect(note).toHaveTextContent(`${higher.length} of the points listed below have a higher D (up to ${num(Math.max(...higher.map((s) => s.desirability)), 3)})`);
    // the list says what it lists and how it is ranked
    const title = "The compromise, then the Pareto points of highest desirability";
    expect(screen.getByRole("heading", { level: 3, name: title })).toBeInTheDocument();
    expect(screen.getByTestId("solutions-note")).toHaveTextContent(`rows 2 to ${sols.length} are the other points of the Pareto front with the highest overall desirability D, highest first`);
    const rows = within(screen.getByRole("table", { name: title })).getAllByRole("row").slice(1);
    expect(rows).toHaveLength(sols.length);
    const cells = rows.map((r) => [...r.querySelectorAll("td")].map((td) => td.textContent ?? ""));
    // row 1 is the optimum table's setting and D, named as the compromise and its front point
    const front = (s: (typeof sols)[number]) => nsga2.pareto.findIndex((p) => Object.entries(s.factors_coded).every(([k, v]) => Math.abs(p.factors_coded[k as keyof typeof p.factors_coded] - v) < 1e-9));
    expect(cells[0][1]).toBe(`compromise (Pareto point ${front(sols[0]) + 1})`);
    expect(cells[0].at(-1)).toBe(num(opt.desirability, 3));
    // the others: each a point of the front, by D highest first, as the heading's D
    sols.slice(1).forEach((s, i) => {
      expect(front(s)).toBeGreaterThanOrEqual(0);
      expect(cells[i + 1][1]).toBe(`Pareto point ${front(s) + 1}`);
      expect(cells[i + 1].at(-1)).toBe(num(s.desirability, 3));
    });
    const ds = sols.slice(1).map((s) => s.desirability);
    expect(ds).toEqual([...ds].sort((a, b) => b - a));
  });

  it("under the desirability method: the optimum is the highest D and the list ranks by D", () => {
    setKey(inject("apiKey"));
    const desirability = { data: { status: "ok", result: reference }, error: null, isLoading: false } as unknown as AnalysisQuery;
    wrap(<OptimumTab study={study} analysis={desirability} />);
    expect(screen.getByRole("heading", { level: 2, name: `Optimum (highest desirability): desirability D ${num(reference.optimum.desirability, 3)}` })).toBeInTheDocument();
    expect(screen.queryByTestId("compromise-note")).toBeNull();
    expect(screen.getByTestId("solutions-note")).toHaveTextContent("Ranked by overall desirability D");
    const rows = within(screen.getByRole("table", { name: "Top solutions, by desirability" })).getAllByRole("row").slice(1);
    expect(rows.map((r) => r.querySelectorAll("td")[1].textContent)).toEqual(reference.solutions.map((_, i) => (i === 0 ? "optimum" : "local optimum")));
    const ds = reference.solutions.map((s) => s.desirability);
    expect(ds[0]).toBe(reference.optimum.desirability);
    expect(Math.max(...ds)).toBe(ds[0]);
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
