import { describe, expect, it } from "vitest";
import type { AnalysisDoc } from "../src/model/analysis";
import { type Criterion, individual, overall } from "../src/model/desirability";
import doc from "./fixtures/reference_optimum.json";

const analysis = doc as unknown as AnalysisDoc;
// the reference study's criteria (examples/reference_study.yaml)
const criteria: Criterion[] = [
  { name: "chopping_rate", goal: "maximize", lower: 84.91, upper: 98.93, importance: 5 },
  { name: "throwing_cv", goal: "minimize", lower: 8.71, upper: 10.98, importance: 3 },
];

describe("desirability", () => {
  it("equals the API's at its optimum, per response and overall", () => {
    const opt = analysis.optimum!;
    const ds = criteria.map((c) => individual(opt.predictions[c.name].value, c, [0, 1]));
    criteria.forEach((c, i) => expect(ds[i]).toBeCloseTo(opt.predictions[c.name].desirability!, 9));
    expect(overall(ds, criteria.map((c) => c.importance!))).toBeCloseTo(opt.desirability!, 9);
  });

  it("ramps to a target, takes the observed range for absent limits, and zero is zero", () => {
    const c: Criterion = { name: "y", goal: "target", target: 5, weight: 1 };
    expect(individual(5, c, [0, 10])).toBe(1);
    expect(individual(2.5, c, [0, 10])).toBeCloseTo(0.5, 12);
    expect(individual(11, c, [0, 10])).toBe(0);
    expect(overall([0.5, 0], [3, 3])).toBe(0);
    expect(overall([0.25, null], [2, 5])).toBeCloseTo(0.25, 12);
  });
});
