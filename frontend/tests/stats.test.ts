import { describe, expect, it } from "vitest";
import { normalQuantile, normalScores } from "../src/model/stats";

describe("normal quantiles", () => {
  it("match published table values", () => {
    // z for 0.975, 0.95, 0.99, 0.999 (standard normal tables)
    expect(normalQuantile(0.975)).toBeCloseTo(1.959964, 5);
    expect(normalQuantile(0.95)).toBeCloseTo(1.644854, 5);
    expect(normalQuantile(0.99)).toBeCloseTo(2.326348, 5);
    expect(normalQuantile(0.001)).toBeCloseTo(-3.090232, 5);
    expect(normalQuantile(0.5)).toBe(0);
  });

  it("gives symmetric scores", () => {
    const s = normalScores(17);
    expect(s[8]).toBeCloseTo(0, 12);
    expect(s[0]).toBeCloseTo(-s[16], 12);
  });
});
