// The demdoe.discrepancy/1 document (docs/contract.md) as the Discrepancy tab reads it. The
// API computes everything; this module only names its parts and derives the per-response
// significance the workflow itself uses (familywise 5 %, Bonferroni over the responses) and
// words the gap's shrink as the HTML report does.
import { num } from "../format";

export interface Slope {
  slope: number;
  se: number;
  p: number;
  unit: string | null;
}

export interface Detected {
  p: number;
  magnitude: number;
  mean_residual: number;
  mean_residual_se: number;
  chi2: number;
  n_settings: number;
  noise_sd: number;
  noise_source: string;
  seed_sd: number;
  trend: { slopes: Record<string, Slope>; steepest: string; text: string } | null;
}

export interface Candidate {
  name: string;
  kind: string;
  parameter: string | string[] | null;
  score: number;
  delta_bic: number;
  delta_bic_vs_none: number;
  weight: number;
  strength: number | Record<string, number>;
  chi2: number;
  p_fit: number;
  absorbed_by_existing: boolean;
}

export interface GapPoint {
  settings: Record<string, number>;
  trials: number;
  measured: number;
  simulated: number;
  residual: number;
  se: number;
}

export interface Gap {
  rmse: number;
  rmse_se: number;
  noise_floor: number;
  points: GapPoint[];
}

/** The residuals over their SE, pooled over responses, on the gap's settings. */
export interface StandardisedGap {
  rms: number;
  /** sqrt(max(0, mean z^2 - 1)): the systematic part, in noise units */
  excess: number;
  chi2: number;
  n: number;
}

export interface GapStandardised {
  before: StandardisedGap;
  after: StandardisedGap;
  /** excess after / before; null when the excess before is 0 (no systematic gap to shrink) */
  shrink: number | null;
  /** high is null when the gap before is not shown beyond noise at this level */
  shrink_interval: { level: number; low: number; high: number | null };
}

export interface DiscrepancyDoc {
  schema: string;
  study: string;
  detected: Record<string, Detected>;
  significant: boolean;
  verdict: "named" | "ambiguous" | "none";
  reason: string;
  effect: string | null;
  candidates: Candidate[];
  ambiguous_between?: string[];
  discriminating_experiment?: {
    settings: Record<string, number>;
    between: string[];
    separation_sd: number;
    predicted_change: Record<string, Record<string, number>>;
  } | null;
  unexplained?: { best_candidate: string; chi2_after_best: number; p_fit: number; rms_standardised: number } | null;
  calibrated: Record<string, number>;
  gap_before: Record<string, Gap>;
  gap_after: Record<string, Gap> | null;
  gap_ratio?: Record<string, number>;
  gap_standardised?: GapStandardised;
  heldout_p?: number;
  heldout: Record<string, number>[];
  training: Record<string, number>[];
  gap_on: "heldout" | "training";
  seeds: number;
  simulations: number;
}

/** A response disagrees when its p is below 5 % over the number of responses. */
export const FAMILYWISE = 0.05;

export interface DetectRow extends Detected {
  response: string;
  significant: boolean;
  threshold: number;
}

export function detectRows(doc: DiscrepancyDoc): DetectRow[] {
  const names = Object.keys(doc.detected);
  const threshold = FAMILYWISE / Math.max(1, names.length);
  return names.map((response) => {
    const d = doc.detected[response];
    return { ...d, response, threshold, significant: d.p < threshold };
  });
}

export interface GapRow {
  response: string;
  before: Gap;
  after: Gap | null;
  ratio: number | null;
}

export function gapRows(doc: DiscrepancyDoc): GapRow[] {
  return Object.keys(doc.gap_before).map((response) => ({
    response,
    before: doc.gap_before[response],
    after: doc.gap_after?.[response] ?? null,
    ratio: doc.gap_ratio?.[response] ?? null,
  }));
}

/** The shrink with its interval, worded as the HTML report's gap block words it. */
export function shrinkText(g: GapStandardised): string {
  const iv = g.shrink_interval;
  const ratio = g.shrink === null ? "none (no systematic gap before)" : num(g.shrink, 3);
  const high = iv.high === null ? "unbounded (the gap before is not shown beyond noise)" : num(iv.high, 3);
  return `Systematic gap (in noise units) after / before: ${ratio}; ${Math.round(100 * iv.level)} % interval ${num(iv.low, 3)} to ${high}.`;
}

const REASONS: Record<string, string> = {
  clearly_best: "one candidate explains the disagreement clearly better than the others",
  indistinguishable: "several candidates explain it about equally well",
  no_disagreement: "the simulation agrees with the measurements (nothing to explain)",
  no_candidate_explains: "no candidate explains the disagreement better than no effect",
  unexplained_residual: "the best explanation still leaves a significant residual",
  no_simulator: "the study has no simulator to switch effects in",
  fails_heldout: "named on the training settings, withdrawn: the held-out residual after it is significant",
};

/** The verdict's reason in words (the code itself when it is a new one). */
export function reasonText(reason: string): string {
  return REASONS[reason] ?? reason;
}

/** A candidate's strength: a number, or one per member of a pair. */
export function strengthText(s: number | Record<string, number>, fmt: (v: number) => string): string {
  if (typeof s === "number") return fmt(s);
  return Object.entries(s)
    .map(([k, v]) => `${k} ${fmt(v)}`)
    .join(", ");
}
