// The analysis document (`demdoe.analysis/1`, docs/contract.md) as the dashboard reads it.
// The API types it as an open object, so the keys the pages use are spelled out here.

export type Row = Record<string, number | string | boolean | null>;

/** One run's diagnostics; a value the analysis leaves undefined (leverage 1, no residual df
 * for the deleted variance) is null. */
export interface RunDiagnostics {
  run: string;
  actual: number;
  predicted: number;
  residual: number;
  leverage: number;
  studentized_internal: number | null;
  studentized_external: number | null;
  cooks_distance: number | null;
  flags: string[];
}

export interface StudentisedPoint {
  run: string;
  /** 1-based position in run order */
  order: number;
  predicted: number;
  t: number;
}

/** The runs whose externally studentised residual is defined, and those whose is not: the
 * residual plots draw the first only (a raw residual in their place, about 1e-15 on an exact
 * fit, would read as a studentised residual of 0). */
export function studentisedPoints(d: RunDiagnostics[]): { points: StudentisedPoint[]; undefinedRuns: string[] } {
  const points: StudentisedPoint[] = [];
  const undefinedRuns: string[] = [];
  d.forEach((x, i) => {
    const t = x.studentized_external;
    if (t === null || !Number.isFinite(t)) undefinedRuns.push(x.run);
    else points.push({ run: x.run, order: i + 1, predicted: x.predicted, t });
  });
  return { points, undefinedRuns };
}

export interface ResponseAnalysis {
  response: string;
  unit: string;
  n_runs: number;
  missing_runs: string[];
  model: { order: string; terms: string[]; aliased_terms: string[]; transform: string; lambda: number; shift: number; reduction: string; removed_terms: string[] };
  fit_summary: { sequential: Row[]; lack_of_fit: Row[]; model_summary: Row[]; suggested: string };
  anova: Row[];
  fit: Record<string, number | null>;
  coefficients: { term: string; estimate: number; se: number | null; ci_low: number | null; ci_high: number | null; vif: number | null }[];
  equation_coded: string;
  equation_actual: string;
  diagnostics: RunDiagnostics[];
  diagnostics_limits: { outlier_t: number | null; cooks: number | null };
  boxcox: BoxCox | null;
  warnings: { code: string; message: string }[];
}

/** The Box-Cox block (solver/rsm/boxcox.py): an end of the interval is null when the
 * interval reaches past the range of λ the solver searched (the curve's first and last λ). */
export interface BoxCox {
  best_lambda: number | null;
  ci_low: number | null;
  ci_high: number | null;
  current_lambda: number;
  recommended: string;
  recommended_lambda: number | null;
  ci_method: string;
  note: string;
  curve: { lambda: number[]; ln_residual_ss: number[] };
}

/** The λ interval in words, an open end as such: "below -3 (open) to 2.859" when the
 * interval reaches past the searched range at its low end (the API's null), never a blank. */
export function boxcoxInterval(b: BoxCox, fmt: (v: number) => string): string {
  const lams = b.curve.lambda.filter((v) => Number.isFinite(v));
  const lo = lams.length ? Math.min(...lams) : null;
  const hi = lams.length ? Math.max(...lams) : null;
  const low = b.ci_low !== null ? fmt(b.ci_low) : lo !== null ? `below ${fmt(lo)} (open)` : "open";
  const high = b.ci_high !== null ? fmt(b.ci_high) : hi !== null ? `above ${fmt(hi)} (open)` : "open";
  return `${low} to ${high}`;
}

export interface Prediction {
  value: number;
  pi_low: number | null;
  pi_high: number | null;
  ci_low: number | null;
  ci_high: number | null;
  desirability: number | null;
}

export interface Solution {
  factors: Record<string, number>;
  factors_coded: Record<string, number>;
  predictions: Record<string, Prediction>;
  desirability?: number | null;
}

export interface AnalysisDoc {
  schema: string;
  study: string;
  responses: Record<string, ResponseAnalysis>;
  method?: string;
  optimum?: Solution;
  solutions?: Solution[];
  pareto?: { factors: Record<string, number>; factors_coded: Record<string, number>; predictions: Record<string, number> }[];
  compromise_rule?: string;
  warnings?: string[];
}

export interface FactorDoc {
  name: string;
  low: number;
  high: number;
  unit?: string;
  symbol?: string | null;
}
