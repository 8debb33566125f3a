// The 95 % prediction interval of one new run at any point of a surface, which the analysis
// document gives only at its solutions: PI = y' +- t(0.975, df) s sqrt(1 + x'(X'X)^-1 x) on
// the fitted (transformed) scale, then transformed back. X is the model matrix of the runs
// the fit used (their coded factors); tests/intervals.test.ts checks the leverages against
// the API's diagnostics and the interval against the API's at its optimum.
import type { FactorDoc, ResponseAnalysis } from "./analysis";
import { parseTerm, symbols, untransform } from "./surface";

/** ln Gamma (Lanczos, g = 7), for the incomplete beta (the coefficients as doubles hold them). */
function lnGamma(x: number): number {
  const c = [0.9999999999998099, 676.5203681218851, -1259.1392167224028, 771.3234287776531, -176.61503916999186,
    12.507343278686905, -0.13857109526572012, 9.984369578019572e-6, 1.5056327351493116e-7];
  if (x < 0.5) return Math.log(Math.PI / Math.sin(Math.PI * x)) - lnGamma(1 - x);
  x -= 1;
  let a = c[0];
  const t = x + 7.5;
  for (let i = 1; i < 9; i++) a += c[i] / (x + i);
  return 0.5 * Math.log(2 * Math.PI) + (x + 0.5) * Math.log(t) - t + Math.log(a);
}

/** Regularised incomplete beta I_x(a, b) by its continued fraction (Lentz). */
function betaInc(x: number, a: number, b: number): number {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  if (x > (a + 1) / (a + b + 2)) return 1 - betaInc(1 - x, b, a);
  const front = Math.exp(a * Math.log(x) + b * Math.log(1 - x) - (lnGamma(a) + lnGamma(b) - lnGamma(a + b))) / a;
  let f = 1, c = 1, d = 0;
  for (let i = 0; i <= 300; i++) {
    const m = Math.floor(i / 2);
    let num: number;
    if (i === 0) num = 1;
    else if (i % 2 === 0) num = (m * (b - m) * x) / ((a + 2 * m - 1) * (a + 2 * m));
    else num = -((a + m) * (a + b + m) * x) / ((a + 2 * m) * (a + 2 * m + 1));
    d = 1 + num * d;
    if (Math.abs(d) < 1e-300) d = 1e-300;
    d = 1 / d;
    c = 1 + num / c;
    if (Math.abs(c) < 1e-300) c = 1e-300;
    const cd = c * d;
    f *= cd;
    if (Math.abs(1 - cd) < 1e-14) break;
  }
  return front * (f - 1);
}

/** P(T <= t) for Student's t with df degrees of freedom. */
export function tCdf(t: number, df: number): number {
  const x = df / (df + t * t);
  const tail = 0.5 * betaInc(x, df / 2, 0.5);
  return t >= 0 ? 1 - tail : tail;
}

/** The t quantile, by bisection on the CDF. */
export function tQuantile(p: number, df: number): number {
  let lo = -1000, hi = 1000;
  for (let i = 0; i < 200; i++) {
    const mid = (lo + hi) / 2;
    if (tCdf(mid, df) < p) lo = mid;
    else hi = mid;
  }
  return (lo + hi) / 2;
}

function invert(m: number[][]): number[][] {
  const n = m.length;
  const a = m.map((row, i) => [...row, ...Array.from({ length: n }, (_, j) => (i === j ? 1 : 0))]);
  for (let col = 0; col < n; col++) {
    let pivot = col;
    for (let r = col + 1; r < n; r++) if (Math.abs(a[r][col]) > Math.abs(a[pivot][col])) pivot = r;
    if (Math.abs(a[pivot][col]) < 1e-12) throw new Error("the model matrix is singular");
    [a[col], a[pivot]] = [a[pivot], a[col]];
    const p = a[col][col];
    for (let j = 0; j < 2 * n; j++) a[col][j] /= p;
    for (let r = 0; r < n; r++) {
      if (r === col) continue;
      const f = a[r][col];
      if (f !== 0) for (let j = 0; j < 2 * n; j++) a[r][j] -= f * a[col][j];
    }
  }
  return a.map((row) => row.slice(n));
}

export interface Interval {
  value: number;
  low: number;
  high: number;
  leverage: number;
}

/** A predictor with intervals, from the response's analysis and its runs' coded factors. */
export function intervalModel(r: ResponseAnalysis, factors: FactorDoc[], coded: Map<string, Record<string, number>>, confidence = 0.95) {
  const syms = symbols(factors);
  const terms = r.coefficients.map((c) => {
    const powers = parseTerm(c.term, syms);
    if (powers === null) throw new Error(`term ${c.term} names no factor of this study`);
    return { estimate: c.estimate, parts: Object.entries(powers).map(([s, p]) => [factors[syms.indexOf(s)].name, p] as const) };
  });
  const row = (x: Record<string, number>) => terms.map((t) => t.parts.reduce((v, [n, p]) => v * Math.pow(x[n], p), 1));
  const used = r.diagnostics.map((d) => coded.get(d.run));
  if (used.some((u) => u === undefined)) throw new Error("a run of the fit has no coded factors");
  const X = used.map((u) => row(u!));
  const k = terms.length;
  const xtx = Array.from({ length: k }, (_, i) => Array.from({ length: k }, (_, j) => X.reduce((s, x) => s + x[i] * x[j], 0)));
  const inv = invert(xtx);
  const residual = r.anova.find((a) => a.source === "Residual");
  const df = Number(residual?.df ?? X.length - k);
  const s = Number(r.fit.std_dev);
  const t = tQuantile(1 - (1 - confidence) / 2, df);
  const { transform, lambda, shift } = r.model;
  const back = (y: number) => untransform(y, transform, lambda, shift);
  return {
    leverage(x: Record<string, number>): number {
      const v = row(x);
      return v.reduce((sum, vi, i) => sum + vi * v.reduce((s2, vj, j) => s2 + inv[i][j] * vj, 0), 0);
    },
    at(x: Record<string, number>): Interval {
      const v = row(x);
      const y = terms.reduce((sum, term, i) => sum + term.estimate * v[i], 0);
      const h = this.leverage(x);
      const half = t * s * Math.sqrt(1 + h);
      const [a, b] = [back(y - half), back(y + half)];
      return { value: back(y), low: Math.min(a, b), high: Math.max(a, b), leverage: h };
    },
  };
}
