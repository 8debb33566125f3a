// The surface plots evaluate the fitted model in the browser; at the optimum the API
// reported, that evaluation must equal the API's own prediction.
import { describe, expect, it } from "vitest";
import type { AnalysisDoc, FactorDoc } from "../src/model/analysis";
import { grid, modelOf, parseTerm, symbols, toActual, toCoded, untransform } from "../src/model/surface";
import doc from "./fixtures/reference_optimum.json";

const factors: FactorDoc[] = [
  { name: "rotor_speed", symbol: "A", low: 1800, high: 2200 },
  { name: "forward_speed", symbol: "B", low: 0.8, high: 1.2 },
  { name: "clearance", symbol: "C", low: 8, high: 12 },
];
const analysis = doc as unknown as AnalysisDoc;

describe("surface model", () => {
  it("parses Design-Expert term labels", () => {
    expect(parseTerm("Intercept", ["A", "B"])).toEqual({});
    expect(parseTerm("A^2B", ["A", "B"])).toEqual({ A: 2, B: 1 });
    expect(parseTerm("ABC", ["A", "B", "C"])).toEqual({ A: 1, B: 1, C: 1 });
    expect(parseTerm("Z", ["A"])).toBeNull();
  });

  it("names factors as the solver does (no I)", () => {
    const many = Array.from({ length: 10 }, (_, i) => ({ name: `x${i}`, low: 0, high: 1 }));
    expect(symbols(many).join("")).toBe("ABCDEFGHJK");
  });

  it("codes and decodes factor values", () => {
    expect(toCoded(factors[0], 2200)).toBe(1);
    expect(toActual(factors[0], -1)).toBe(1800);
    expect(toCoded(factors[2], 11)).toBeCloseTo(0.5, 12);
  });

  it("predicts the API's optimum for every response", () => {
    const opt = analysis.optimum!;
    for (const [name, r] of Object.entries(analysis.responses)) {
      const y = modelOf(r, factors).predict(opt.factors_coded);
      expect(y).toBeCloseTo(opt.predictions[name].value, 8);
    }
  });

  it("reproduces the fitted values of the design runs", () => {
    const r = analysis.responses.chopping_rate;
    const model = modelOf(r, factors);
    // the BBD's run with A = +1, B = +1, C = 0 (coded), as the diagnostics list it
    const at = model.predict({ rotor_speed: 1, forward_speed: 1, clearance: 0 });
    const fitted = r.diagnostics.map((d) => d.predicted);
    expect(fitted.some((p) => Math.abs(p - at) < 1e-8)).toBe(true);
  });

  it("undoes the response transforms", () => {
    expect(untransform(Math.log(5 + 1), "log", 0, 1)).toBeCloseTo(5, 12);
    expect(untransform(Math.sqrt(9), "sqrt", 0.5, 0)).toBeCloseTo(9, 12);
    expect(untransform(1 / 4, "inverse", -1, 0)).toBeCloseTo(4, 12);
  });

  it("lays a grid over two factors with the others fixed", () => {
    const model = modelOf(analysis.responses.chopping_rate, factors);
    const { xs, z } = grid(model, "rotor_speed", "forward_speed", { clearance: 0 }, 5);
    expect(xs).toEqual([-1, -0.5, 0, 0.5, 1]);
    expect(z[4][0]).toBeCloseTo(model.predict({ rotor_speed: -1, forward_speed: 1, clearance: 0 }), 12);
  });
});
