// The optimizer settings the Optimum tab edits (a study document's `optimizer` block): the
// method and NSGA-II's search size and compromise rule. They go to the API as the
// `optimizer` of POST /studies/{id}/criteria, which checks them as it checks a document.
import type { components } from "../api/schema";

type Change = components["schemas"]["OptimizerChange"];
export type Compromise = components["schemas"]["Compromise"];
export const COMPROMISES: Compromise[] = ["pseudo_weights", "asf", "knee"];

/** NSGA-II's limits as the document schema states them (solver/study/schema.py, Optimizer):
 * the form refuses what the API would, before asking it. */
export const LIMITS = { population: [8, 2000], generations: [1, 10000] } as const;

/** What the form holds: numbers as typed (blank: keep the document's value). */
export interface OptimizerForm {
  method: "desirability" | "nsga2";
  population: string;
  generations: string;
  compromise: Compromise;
}

/** The form for a document's optimizer block (absent fields: the schema's defaults). */
export function optimizerForm(block: unknown): OptimizerForm {
  const o = (block ?? {}) as Partial<Record<keyof OptimizerForm, unknown>>;
  const text = (v: unknown) => (typeof v === "number" ? String(v) : "");
  return {
    method: o.method === "nsga2" ? "nsga2" : "desirability",
    population: text(o.population),
    generations: text(o.generations),
    compromise: COMPROMISES.includes(o.compromise as Compromise) ? (o.compromise as Compromise) : "pseudo_weights",
  };
}

/** Each NSGA-II setting the API would refuse, with the message shown beside it. */
export function optimizerErrors(f: OptimizerForm): { key: "population" | "generations"; message: string }[] {
  if (f.method !== "nsga2") return [];
  const out: { key: "population" | "generations"; message: string }[] = [];
  for (const key of ["population", "generations"] as const) {
    const raw = f[key].trim();
    if (raw === "") continue;
    const [lo, hi] = LIMITS[key];
    const v = Number(raw);
    if (!Number.isInteger(v) || v < lo || v > hi) out.push({ key, message: `a whole number from ${lo} to ${hi}` });
  }
  return out;
}

/** The request's `optimizer`: the method, and NSGA-II's settings when it is chosen (a blank
 * number is left out, so the document keeps its value). */
export function optimizerChange(f: OptimizerForm): Change {
  if (f.method !== "nsga2") return { method: f.method };
  const out: Change = { method: f.method, compromise: f.compromise };
  if (f.population.trim() !== "") out.population = Number(f.population);
  if (f.generations.trim() !== "") out.generations = Number(f.generations);
  return out;
}
