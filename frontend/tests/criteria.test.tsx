// The Optimum tab's criteria form: numbers kept as typed, checked before the API is asked as
// the API checks them (parseCriteria, the New study form's check), and the API's own refusal
// shown beside the field it names when it disagrees. Against the real API (api-server.ts).
import { fireEvent, screen } from "@testing-library/react";
import { describe, expect, inject, it, vi } from "vitest";
import { setKey } from "../src/api/auth";
import { ApiError, type StudyOut, makeClient, unwrap } from "../src/api/client";
import { type FieldError, parseCriteria } from "../src/model/studyForm";
import { OptimumTab } from "../src/pages/study/OptimumTab";
import type { AnalysisQuery } from "../src/pages/study/useAnalysis";
import nsga2 from "./fixtures/reference_nsga2.json";
import { makeSurrogateStudy } from "./surrogateStudy";
import { wrap } from "./wrap";

vi.mock("../src/api/client", async (orig) => {
  const real = await orig<typeof import("../src/api/client")>();
  return { ...real, api: real.makeClient(inject("apiUrl")) };
});
const api = makeClient(inject("apiUrl"));


// the reference study as the tab reads it (as in pareto.test.tsx)
const reference = {
  id: 2_000_000_000,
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
const analysis = { data: { status: "ok", result: nsga2 }, error: null, isLoading: false } as unknown as AnalysisQuery;
const submit = () => screen.getByRole("button", { name: "Re-optimise with these criteria" });

/** A surrogate study made through the API (it stays running: no worker here). */
async function realStudy(): Promise<StudyOut> {
  return makeSurrogateStudy(api, "vitest criteria");
}

describe("the criteria form", () => {
  it("keeps a number as typed and refuses, beside the field, what the API would", () => {
    wrap(<OptimumTab study={reference} analysis={analysis} />);
    const lower = screen.getByLabelText("Lower", { selector: "#crit-0-lower" });
    // on the way to 84.5: "84." stays "84." (not read back as 84)
    fireEvent.change(lower, { target: { value: "84." } });
    expect(lower).toHaveValue("84.");
    fireEvent.change(lower, { target: { value: "84.5" } });
    expect(lower).toHaveValue("84.5");
    expect(submit()).toBeEnabled();

    fireEvent.change(screen.getByLabelText("Weight", { selector: "#crit-0-weight" }), { target: { value: "20" } });
    expect(document.getElementById("crit-responses-0-weight-error")).toHaveTextContent("weight must be from 0.1 to 10");
    expect(screen.getByLabelText("Weight", { selector: "#crit-0-weight" })).toHaveAttribute("aria-invalid", "true");
    expect(submit()).toBeDisabled();
    fireEvent.change(screen.getByLabelText("Weight", { selector: "#crit-0-weight" }), { target: { value: "1" } });
    fireEvent.change(screen.getByLabelText("Upper", { selector: "#crit-0-upper" }), { target: { value: "80" } });
    expect(document.getElementById("crit-responses-0-upper-error")).toHaveTextContent("upper (80) must be greater than lower (84.5)");
    expect(submit()).toBeDisabled();
    fireEvent.change(screen.getByLabelText("Upper", { selector: "#crit-0-upper" }), { target: { value: "99" } });
    expect(screen.queryByRole("alert")).toBeNull();
    expect(submit()).toBeEnabled();
  });

  it("refuses each bad criterion the API refuses, under the field the API names", async () => {
    setKey(inject("apiKey"));
    const study = await realStudy();
    const base = { goal: "maximize", lower: "", upper: "", target: "", weight: "1", importance: "3" };
    const cases: [Partial<typeof base>, string][] = [
      [{ lower: "5", upper: "1" }, "responses.0.upper"],
      [{ weight: "20" }, "responses.0.weight"],
      [{ importance: "7" }, "responses.0.importance"],
      [{ goal: "target", target: "10", lower: "0", upper: "5" }, "responses.0.target"],
      [{ goal: "in_range", lower: "1" }, "responses.0.upper"],
    ];
    for (const [change, field] of cases) {
      const typed = { ...base, ...change };
      const errors: FieldError[] = [];
      parseCriteria(typed, "responses.0", errors);
      expect([change, errors.map((e) => e.field)]).toEqual([change, [field]]);
      const num = (v: string) => (v === "" ? null : Number(v));
      const body = { responses: [{ name: "y1", goal: typed.goal as "maximize", lower: num(typed.lower), upper: num(typed.upper), target: num(typed.target), weight: num(typed.weight), importance: num(typed.importance) }] };
      const err = await api.POST("/studies/{study_id}/criteria", { params: { path: { study_id: study.id } }, body }).then(unwrap).catch((e) => e);
      expect(err).toBeInstanceOf(ApiError);
      // the API names the response (responses.0) or its field (responses.0.weight)
      expect([change, err.status, String(err.field).startsWith("responses.0")]).toEqual([change, 422, true]);
    }
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: study.id } } }));
  });

  it("shows the API's refusal beside the response it names", async () => {
    setKey(inject("apiKey"));
    // the tab's responses are not this study's: only the API can know
    const study = await realStudy();
    wrap(<OptimumTab study={{ ...reference, id: study.id }} analysis={analysis} />);
    fireEvent.change(screen.getByLabelText("Goal", { selector: "#crit-0-goal" }), { target: { value: "minimize" } });
    fireEvent.click(submit());
    const err = await screen.findByRole("alert", {}, { timeout: 10_000 });
    expect(err.id).toBe("crit-responses-0-error");
    expect(err).toHaveTextContent("the study has no response 'chopping_rate'");
    expect(err).toHaveTextContent("one of y1");
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: study.id } } }));
  });
});
