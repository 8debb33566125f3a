// Derringer-Suich desirability as the solver computes it (solver/optimize/desirability.py),
// for the desirability contour: each prediction ramps to d in [0, 1] between its limits
// (the study's, else the observed range), D = (prod d_i^r_i)^(1 / sum r_i) over the
// responses with a goal. tests/desirability.test.ts checks it against the API's optimum.

export interface Criterion {
  name: string;
  goal?: string;
  lower?: number | null;
  upper?: number | null;
  target?: number | null;
  weight?: number;
  weight_upper?: number | null;
  importance?: number;
}

const clip = (v: number) => Math.min(1, Math.max(0, v));

/** d of one prediction; null for goal none. `observed` supplies absent limits. */
export function individual(y: number, c: Criterion, observed: [number, number]): number | null {
  const goal = c.goal ?? "none";
  if (goal === "none") return null;
  const lo = c.lower ?? observed[0];
  const hi = c.upper ?? observed[1];
  const w = c.weight ?? 1;
  const wu = c.weight_upper ?? w;
  if (goal === "maximize") return clip((y - lo) / (hi - lo)) ** w;
  if (goal === "minimize") return clip((hi - y) / (hi - lo)) ** w;
  if (goal === "in_range") return y >= lo && y <= hi ? 1 : 0;
  const t = c.target ?? (lo + hi) / 2;
  if (y >= lo && y <= t) return (t - lo <= 0 ? 1 : clip((y - lo) / (t - lo))) ** w;
  if (y > t && y <= hi) return (hi - t <= 0 ? 1 : clip((hi - y) / (hi - t))) ** wu;
  return 0;
}

/** The importance-weighted geometric mean of the d's (goal-less responses left out). */
export function overall(ds: (number | null)[], importances: number[]): number {
  let logSum = 0;
  let weight = 0;
  for (let i = 0; i < ds.length; i++) {
    const d = ds[i];
    if (d === null) continue;
    if (d <= 0) return 0;
    logSum += importances[i] * Math.log(d);
    weight += importances[i];
  }
  return weight ? Math.exp(logSum / weight) : 0;
}
