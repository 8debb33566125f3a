// The new-study form's state and the study document it stands for. Validation here mirrors
// the API's (solver/study/schema.py) and names fields as the API does ("factors.0.low"), so
// an error from either is shown beside the same input.

export type Doc = Record<string, unknown>;

export interface FactorRow {
  name: string;
  unit: string;
  low: string;
  high: string;
  extra: Doc; // keys the form does not edit (symbol, column, levels), kept as they were
}

export interface ResponseRow extends CriteriaText {
  name: string;
  unit: string;
  metric: string; // the LIGGGHTS output this response is read from
  extra: Doc;
}

export interface FormState {
  name: string;
  description: string;
  factors: FactorRow[];
  design: {
    type: string;
    center_points: string;
    placement: string;
    alpha: string;
    levels: string;
    seed: string;
    randomize: boolean;
  };
  responses: ResponseRow[];
  order: string;
  backend: string;
  fidelity: string;
  surrogate: string; // the surrogate block (JSON) without "backend"
  base: Doc; // the rest of a document the form started from (optimizer, model options)
}

export interface FieldError {
  field: string;
  message: string;
  hint?: string | null;
}

export const GOALS = ["maximize", "minimize", "target", "in_range", "none"];
export const DESIGNS = [
  ["box_behnken", "Box-Behnken"],
  ["central_composite", "Central composite (CCD)"],
  ["full_factorial", "Full factorial"],
];
export const PLACEMENTS = [
  ["circumscribed", "circumscribed (axial points outside the box)"],
  ["inscribed", "inscribed"],
  ["face_centred", "face-centred (alpha = 1)"],
];
export const ALPHAS = ["rotatable", "orthogonal", "spherical", "practical"];
export const ORDERS = ["auto", "mean", "linear", "2fi", "quadratic", "cubic"];
export const FIDELITIES = ["smoke", "bench", "study"];

const IDENT = /^[A-Za-z][A-Za-z0-9_]{0,63}$/;

export function blankFactor(i: number): FactorRow {
  return { name: `x${i + 1}`, unit: "", low: "-1", high: "1", extra: {} };
}

export function blankResponse(i: number): ResponseRow {
  return {
    name: `y${i + 1}`, unit: "", goal: "maximize", lower: "", upper: "", target: "",
    weight: "1", importance: "3", metric: "", extra: {},
  };
}

export function blankForm(): FormState {
  return {
    name: "",
    description: "",
    factors: [0, 1, 2].map(blankFactor),
    design: { type: "box_behnken", center_points: "", placement: "circumscribed", alpha: "rotatable", levels: "2", seed: "1", randomize: true },
    responses: [blankResponse(0)],
    order: "quadratic",
    backend: "liggghts",
    fidelity: "smoke",
    surrogate: "",
    base: {},
  };
}

const str = (v: unknown): string => (v === null || v === undefined ? "" : String(v));

function without(obj: Doc, keys: string[]): Doc {
  const out: Doc = {};
  for (const [k, v] of Object.entries(obj)) if (!keys.includes(k)) out[k] = v;
  return out;
}

/** The form for an existing study's document ("Edit as new"). */
export function fromDocument(doc: Doc): FormState {
  const f = blankForm();
  const design = (doc.design ?? {}) as Doc;
  const model = (doc.model ?? {}) as Doc;
  const sim = (doc.simulation ?? null) as Doc | null;
  const metrics = ((sim?.responses ?? {}) as Record<string, string>) ?? {};
  f.name = str(doc.name);
  f.description = str(doc.description);
  f.factors = ((doc.factors ?? []) as Doc[]).map((x) => ({
    name: str(x.name), unit: str(x.unit), low: str(x.low), high: str(x.high),
    extra: without(x, ["name", "unit", "low", "high"]),
  }));
  f.responses = ((doc.responses ?? []) as Doc[]).map((r) => ({
    name: str(r.name), unit: str(r.unit), goal: str(r.goal ?? "none"), lower: str(r.lower),
    upper: str(r.upper), target: str(r.target), weight: str(r.weight ?? 1),
    importance: str(r.importance ?? 3), metric: str(metrics[str(r.name)]),
    extra: without(r, ["name", "unit", "goal", "lower", "upper", "target", "weight", "importance"]),
  }));
  f.design = {
    type: str(design.type || "box_behnken"),
    center_points: str(design.center_points),
    placement: str(design.placement || "circumscribed"),
    alpha: str(design.alpha ?? "rotatable"),
    levels: str(design.levels ?? 2),
    seed: str(design.seed ?? 1),
    randomize: design.randomize !== false,
  };
  f.order = str(model.order || "auto");
  if (sim && sim.backend === "surrogate") {
    f.backend = "surrogate";
    f.surrogate = JSON.stringify(without(sim, ["backend"]), null, 2);
  } else if (sim) {
    f.backend = "liggghts";
    f.fidelity = str(sim.fidelity || "smoke");
  }
  f.base = {
    ...without(doc, ["name", "description", "factors", "design", "responses", "simulation"]),
    design: without(design, ["type", "center_points", "placement", "alpha", "levels", "seed", "randomize"]),
    model: without(model, ["order"]),
    simulation: sim && sim.backend !== "surrogate" ? without(sim, ["fidelity", "responses", "backend"]) : {},
  };
  return f;
}

function number(v: string, field: string, errors: FieldError[], required = true): number | undefined {
  const t = v.trim();
  if (!t) {
    if (required) errors.push({ field, message: "a number is required" });
    return undefined;
  }
  const n = Number(t);
  if (!Number.isFinite(n)) {
    errors.push({ field, message: `"${t}" is not a number` });
    return undefined;
  }
  return n;
}

/** A whole number from `min` to `max` as typed (blank: undefined, an error if `required`),
 * with the message the forms show beside the field. */
export function integer(v: string, field: string, errors: FieldError[], min: number, max: number, required = false): number | undefined {
  const n = number(v, field, errors, required);
  if (n === undefined) return undefined;
  if (!Number.isInteger(n) || n < min || n > max) {
    errors.push({ field, message: `must be a whole number from ${min} to ${max}` });
    return undefined;
  }
  return n;
}

/** A response's optimisation criteria as typed (numbers as strings; blank: not given). */
export interface CriteriaText {
  goal: string;
  lower: string;
  upper: string;
  target: string;
  weight: string;
  importance: string;
}

/** The criteria as the document holds them (a blank number left out). */
export interface Criteria {
  goal: string;
  lower?: number;
  upper?: number;
  target?: number;
  weight?: number;
  importance?: number;
}

/** A response's criteria, checked as the API's Response schema checks them
 * (solver/study/schema.py: a goal's limits, upper above lower, a target within them, the
 * weight's and importance's ranges), the errors named `${prefix}.lower` and so on. One
 * check for both forms that edit criteria: the New study form and the Optimum tab's. A
 * target is read only for goal "target" (the only goal that shows it). */
export function parseCriteria(r: CriteriaText, prefix: string, errors: FieldError[]): Criteria {
  const p = prefix;
  const out: Criteria = { goal: r.goal };
  const lower = number(r.lower, `${p}.lower`, errors, r.goal === "in_range");
  const upper = number(r.upper, `${p}.upper`, errors, r.goal === "in_range");
  const target = r.goal === "target" ? number(r.target, `${p}.target`, errors) : undefined;
  if (lower !== undefined) out.lower = lower;
  if (upper !== undefined) out.upper = upper;
  if (target !== undefined) out.target = target;
  if (lower !== undefined && upper !== undefined && !(upper > lower)) errors.push({ field: `${p}.upper`, message: `upper (${upper}) must be greater than lower (${lower})` });
  if (target !== undefined && lower !== undefined && target < lower) errors.push({ field: `${p}.target`, message: "target must not be below lower" });
  if (target !== undefined && upper !== undefined && target > upper) errors.push({ field: `${p}.target`, message: "target must not be above upper" });
  const w = number(r.weight, `${p}.weight`, errors, false);
  if (w !== undefined && (w < 0.1 || w > 10)) errors.push({ field: `${p}.weight`, message: "weight must be from 0.1 to 10" });
  if (w !== undefined) out.weight = w;
  const imp = integer(r.importance, `${p}.importance`, errors, 1, 5);
  if (imp !== undefined) out.importance = imp;
  return out;
}

/** The document and the problems found before the API is asked. */
export function toDocument(f: FormState): { doc: Doc; errors: FieldError[] } {
  const errors: FieldError[] = [];
  if (!f.name.trim()) errors.push({ field: "name", message: "must not be empty" });
  const names: string[] = [];
  const factors = f.factors.map((x, i) => {
    const p = `factors.${i}`;
    if (!IDENT.test(x.name)) errors.push({ field: `${p}.name`, message: "must start with a letter and hold only letters, digits and '_' (at most 64)" });
    names.push(x.name);
    const low = number(x.low, `${p}.low`, errors);
    const high = number(x.high, `${p}.high`, errors);
    if (low !== undefined && high !== undefined && !(high > low)) {
      errors.push({ field: `${p}.high`, message: `high (${high}) must be greater than low (${low})` });
    }
    const out: Doc = { ...x.extra, name: x.name, low, high };
    if (x.unit) out.unit = x.unit;
    return out;
  });
  if (factors.length < 1) errors.push({ field: "factors", message: "a study needs at least one factor" });
  const k = factors.length;
  const d = f.design;
  if (d.type === "box_behnken" && (k < 3 || k > 7)) errors.push({ field: "design.type", message: `Box-Behnken needs 3 to 7 factors, the study has ${k}` });
  if (d.type === "central_composite" && (k < 2 || k > 8)) errors.push({ field: "design.type", message: `a central composite needs 2 to 8 factors, the study has ${k}` });
  const design: Doc = { ...((f.base.design as Doc) ?? {}), type: d.type, randomize: d.randomize };
  const cp = integer(d.center_points, "design.center_points", errors, 0, 50);
  if (cp !== undefined) design.center_points = cp;
  const seed = integer(d.seed, "design.seed", errors, 0, Number.MAX_SAFE_INTEGER);
  if (seed !== undefined) design.seed = seed;
  if (d.type === "central_composite") {
    design.placement = d.placement;
    if (d.placement !== "face_centred") {
      if (ALPHAS.includes(d.alpha)) design.alpha = d.alpha;
      else {
        const a = number(d.alpha, "design.alpha", errors);
        if (a !== undefined && !(a > 0 && a <= 10)) errors.push({ field: "design.alpha", message: "alpha must be above 0 and at most 10" });
        design.alpha = a;
      }
    }
  }
  if (d.type === "full_factorial") design.levels = Number(d.levels);

  const metrics: Record<string, string> = {};
  const responses = f.responses.map((r, i) => {
    const p = `responses.${i}`;
    if (!IDENT.test(r.name)) errors.push({ field: `${p}.name`, message: "must start with a letter and hold only letters, digits and '_' (at most 64)" });
    names.push(r.name);
    const out: Doc = { ...r.extra, name: r.name, ...parseCriteria(r, p, errors) };
    if (r.unit) out.unit = r.unit;
    if (f.backend === "liggghts") {
      if (!r.metric.trim()) errors.push({ field: `${p}.metric`, message: "name the simulation output this response is read from" });
      metrics[r.name] = r.metric.trim();
    }
    return out;
  });
  if (responses.length < 1) errors.push({ field: "responses", message: "a study needs at least one response" });
  const dup = [...new Set(names.filter((n, i) => names.indexOf(n) !== i))];
  if (dup.length) errors.push({ field: "factors", message: `names must be unique across factors and responses: ${dup.join(", ")}` });

  let simulation: Doc;
  if (f.backend === "surrogate") {
    let spec: unknown = null;
    try {
      spec = JSON.parse(f.surrogate || "{}");
    } catch (e) {
      errors.push({ field: "simulation", message: `not valid JSON: ${(e as Error).message}` });
    }
    simulation = { ...(spec && typeof spec === "object" ? (spec as Doc) : {}), backend: "surrogate" };
  } else {
    simulation = { ...((f.base.simulation as Doc) ?? {}), fidelity: f.fidelity, responses: metrics };
  }
  const doc: Doc = {
    ...without(f.base, ["design", "model", "simulation"]),
    name: f.name,
    factors,
    design,
    responses,
    model: { ...((f.base.model as Doc) ?? {}), order: f.order },
    simulation,
  };
  if (f.description) doc.description = f.description;
  return { doc, errors };
}

/** Where an error goes: the longest field path the form shows that the error's field starts with. */
export function placeError(field: string | null | undefined, shown: string[]): string {
  if (!field) return "";
  let best = "";
  for (const s of shown) {
    if ((field === s || field.startsWith(`${s}.`)) && s.length > best.length) best = s;
  }
  return best;
}
