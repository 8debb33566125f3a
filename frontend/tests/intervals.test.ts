// The browser's prediction intervals against the solver's: leverages at the design points
// (the API's diagnostics) and the 95 % PI at the optimum (the API's optimum).
import { readFileSync } from "node:fs";
import { resolve } from "node:path";
import { describe, expect, it } from "vitest";
import type { AnalysisDoc, FactorDoc } from "../src/model/analysis";
import { intervalModel, tQuantile } from "../src/model/intervals";
import doc from "./fixtures/reference_optimum.json";

const analysis = doc as unknown as AnalysisDoc;
const factors: FactorDoc[] = [
  { name: "rotor_speed", symbol: "A", low: 1800, high: 2200 },
  { name: "forward_speed", symbol: "B", low: 0.8, high: 1.2 },
  { name: "clearance", symbol: "C", low: 8, high: 12 },
];

// the coded factors of the published design's 17 runs (examples/reference_bbd_results.csv)
function codedRuns(): Map<string, Record<string, number>> {
  const text = readFileSync(resolve(__dirname, "../../examples/reference_bbd_results.csv"), "utf8").trim().split("\n");
  const head = text[0].split(",");
  const col = (name: string) => head.indexOf(name);
  return new Map(
    text.slice(1).map((line) => {
      const v = line.split(",");
      return [v[col("run")], { rotor_speed: Number(v[col("A_rotor_speed_coded")]), forward_speed: Number(v[col("B_forward_speed_coded")]), clearance: Number(v[col("C_clearance_coded")]) }];
    }),
  );
}

describe("prediction intervals", () => {
  it("t quantiles match published tables", () => {
    expect(tQuantile(0.975, 7)).toBeCloseTo(2.364624, 5);
    expect(tQuantile(0.975, 1)).toBeCloseTo(12.7062, 3);
    expect(tQuantile(0.95, 30)).toBeCloseTo(1.697261, 5);
  });

  it("leverages at the design points equal the API's", () => {
    const coded = codedRuns();
    for (const r of Object.values(analysis.responses)) {
      const m = intervalModel(r, factors, coded);
      for (const d of r.diagnostics) expect(m.leverage(coded.get(d.run)!)).toBeCloseTo(d.leverage, 8);
    }
  });

  it("the 95 % PI at the optimum equals the API's", () => {
    const opt = analysis.optimum!;
    for (const [name, r] of Object.entries(analysis.responses)) {
      const pi = intervalModel(r, factors, codedRuns()).at(opt.factors_coded);
      expect(pi.value).toBeCloseTo(opt.predictions[name].value, 8);
      expect(pi.low).toBeCloseTo(opt.predictions[name].pi_low!, 6);
      expect(pi.high).toBeCloseTo(opt.predictions[name].pi_high!, 6);
    }
  });
});
