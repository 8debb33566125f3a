// Evaluating a fitted model where the API has not: over a grid for the response-surface
// plots. The model is the analysis' coded coefficients (terms labelled as Design-Expert
// labels them: A, AB, A^2, A^2B ...) with its response transform undone, so a surface
// point equals the API's own prediction there (tests/surface.test.ts checks it against the
// optimum the API reported).
import type { FactorDoc, ResponseAnalysis } from "./analysis";

const LETTERS = "ABCDEFGHJKLMNOPQRSTUVWXYZ".split(""); // as the solver: no I

/** Each factor's symbol, as solver/study/schema.py's Study.symbols() gives it. */
export function symbols(factors: FactorDoc[]): string[] {
  return factors.map((f, i) => f.symbol || LETTERS[i]);
}

/** A term label as powers per symbol: "A^2B" -> {A: 2, B: 1}; "Intercept" -> {}. */
export function parseTerm(label: string, known: string[]): Record<string, number> | null {
  if (label === "Intercept" || label === "1") return {};
  const out: Record<string, number> = {};
  const bySize = [...known].sort((a, b) => b.length - a.length);
  let rest = label.replace(/\s|\*/g, "");
  while (rest) {
    const sym = bySize.find((s) => rest.startsWith(s));
    if (!sym) return null;
    rest = rest.slice(sym.length);
    let power = 1;
    const m = /^\^(\d+)/.exec(rest);
    if (m) {
      power = Number(m[1]);
      rest = rest.slice(m[0].length);
    }
    out[sym] = (out[sym] ?? 0) + power;
  }
  return out;
}

export function toCoded(f: FactorDoc, actual: number): number {
  return (actual - (f.high + f.low) / 2) / ((f.high - f.low) / 2);
}

export function toActual(f: FactorDoc, coded: number): number {
  return (f.high + f.low) / 2 + coded * ((f.high - f.low) / 2);
}

/** y from the transformed scale y' = (y + shift)^lambda (log at lambda 0). */
export function untransform(yt: number, transform: string, lambda: number, shift: number): number {
  if (transform === "none") return yt;
  if (lambda === 0) return Math.exp(yt) - shift;
  return Math.pow(yt, 1 / lambda) - shift;
}

export interface Model {
  predict(coded: Record<string, number>): number; // coded by factor name
}

export function modelOf(r: ResponseAnalysis, factors: FactorDoc[]): Model {
  const syms = symbols(factors);
  const terms = r.coefficients.map((c) => {
    const powers = parseTerm(c.term, syms);
    if (powers === null) throw new Error(`term ${c.term} names no factor of this study`);
    const parts = Object.entries(powers).map(([s, p]) => [factors[syms.indexOf(s)].name, p] as const);
    return { estimate: c.estimate, parts };
  });
  const { transform, lambda, shift } = r.model;
  return {
    predict(coded) {
      let y = 0;
      for (const t of terms) {
        let v = t.estimate;
        for (const [name, p] of t.parts) v *= Math.pow(coded[name], p);
        y += v;
      }
      return untransform(y, transform, lambda, shift);
    },
  };
}

/** Predictions over an n x n grid of two factors (coded -1..1), the others held fixed. */
export function grid(model: Model, x: string, y: string, fixed: Record<string, number>, n = 31, span = 1) {
  const xs = Array.from({ length: n }, (_, i) => -span + (2 * span * i) / (n - 1));
  const z = xs.map((cy) => xs.map((cx) => model.predict({ ...fixed, [x]: cx, [y]: cy })));
  return { xs, z };
}
