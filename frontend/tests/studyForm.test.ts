import { describe, expect, it } from "vitest";
import { blankForm, fromDocument, placeError, toDocument } from "../src/model/studyForm";

describe("the study form", () => {
  it("names fields as the API does", () => {
    const f = blankForm();
    f.factors[1].high = "-5";
    f.factors[2].name = "2bad";
    f.responses[0].goal = "target";
    const fields = toDocument(f).errors.map((e) => e.field);
    expect(fields).toEqual(expect.arrayContaining(["name", "factors.1.high", "factors.2.name", "responses.0.target", "responses.0.metric"]));
  });

  it("checks a response's criteria as the API's schema does", () => {
    const f = blankForm();
    f.responses[0] = { ...f.responses[0], goal: "target", lower: "1", upper: "5", target: "7", weight: "0.05", importance: "2.5" };
    const fields = toDocument(f).errors.map((e) => `${e.field}: ${e.message}`);
    expect(fields).toEqual(expect.arrayContaining([
      "responses.0.target: target must not be above upper",
      "responses.0.weight: weight must be from 0.1 to 10",
      "responses.0.importance: must be a whole number from 1 to 5",
    ]));
    f.responses[0] = { ...f.responses[0], goal: "in_range", lower: "1", upper: "", target: "", weight: "1", importance: "3" };
    expect(toDocument(f).errors.map((e) => e.field)).toContain("responses.0.upper");
  });

  it("places an API error at the deepest field shown", () => {
    const shown = ["factors", "factors.0", "factors.0.low", "simulation"];
    expect(placeError("factors.0.low", shown)).toBe("factors.0.low");
    expect(placeError("factors.0", shown)).toBe("factors.0");
    expect(placeError("simulation.models.y", shown)).toBe("simulation");
    expect(placeError("optimizer.starts", shown)).toBe("");
  });

  it("round-trips a document, keeping what it does not edit", () => {
    const doc = {
      name: "s", factors: [{ name: "a", low: 0, high: 1, symbol: "Q", column: "a_col" }, { name: "b", low: 2, high: 4 }, { name: "c", low: 0, high: 1 }],
      design: { type: "central_composite", alpha: 1.5, placement: "circumscribed", blocks: 2, seed: 3, randomize: true },
      responses: [{ name: "y", goal: "maximize", lower: 1, upper: 2, weight: 1, importance: 3, column: "Y" }],
      model: { order: "quadratic", reduction: "aicc" },
      optimizer: { method: "nsga2" },
      simulation: { fidelity: "smoke", responses: { y: "chopping_rate_pct" }, straw_ground: true },
    };
    const { doc: back, errors } = toDocument(fromDocument(doc));
    expect(errors).toEqual([]);
    expect(back).toEqual({ ...doc, factors: [doc.factors[0], doc.factors[1], doc.factors[2]], simulation: { straw_ground: true, fidelity: "smoke", responses: { y: "chopping_rate_pct" } } });
  });
});
