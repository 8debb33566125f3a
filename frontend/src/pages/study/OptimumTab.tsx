// The optimum: the chosen setting with its prediction intervals, the top solutions, the
// Pareto front when the study used NSGA-II (any point pickable), the confirmation against a
// measured data set (Confirmation.tsx), and the criteria and the optimizer, editable.
// New criteria or a new optimizer (desirability or NSGA-II, its population and generations)
// re-optimise the study in place (POST /studies/{id}/criteria): the API stores them in the
// study's document and analyses it again from the runs it has (no runs repeated).
import { useMutation, useQueryClient } from "@tanstack/react-query";
import { useCallback, useMemo, useState } from "react";
import { ApiError, type StudyOut, api, unwrap } from "../../api/client";
import { type Column, DataTable } from "../../components/DataTable";
import { ErrorText } from "../../components/ErrorText";
import { num } from "../../format";
import type { AnalysisDoc, FactorDoc, Solution } from "../../model/analysis";
import { individual, overall } from "../../model/desirability";
import { grid, modelOf, toActual } from "../../model/surface";
import { type CriteriaText, type FieldError, GOALS, parseCriteria, placeError } from "../../model/studyForm";
import { COMPROMISES, type OptimizerForm, optimizerChange, optimizerErrors, optimizerForm } from "../../model/optimizer";
import { Plot, plotText } from "../../plots/Plot";
import { AnalysisState } from "./AnalysisTab";
import { Confirmation } from "./Confirmation";
import type { AnalysisQuery } from "./useAnalysis";

export function OptimumTab({ study, analysis }: { study: StudyOut; analysis: AnalysisQuery }) {
  return <AnalysisState analysis={analysis}>{(doc) => <Optimum study={study} doc={doc} />}</AnalysisState>;
}

type Resp = { name: string; goal?: string; lower?: number | null; upper?: number | null; target?: number | null; weight?: number; importance?: number } & Record<string, unknown>;

/** A response's criteria as the form holds them: numbers as typed, so "84." or "-" can be
 * typed on the way to a number (each keystroke is not read back through Number). */
type CriterionText = CriteriaText & { name: string };
const CRITERIA_KEYS = ["lower", "upper", "target", "weight", "importance"] as const;

function criteriaText(responses: Resp[]): CriterionText[] {
  const text = (v: unknown) => (v === null || v === undefined ? "" : String(v));
  return responses.map((r) => ({
    name: r.name, goal: r.goal ?? "none", lower: text(r.lower), upper: text(r.upper), target: text(r.target),
    weight: text(r.weight), importance: text(r.importance),
  }));
}

/** The criteria as the request sends them, and what the API would refuse (checked as the New
 * study form checks a response: parseCriteria), each named as the API names it
 * (responses.0.upper). */
function readCriteria(rows: CriterionText[]): { criteria: (Resp & { goal: string })[]; errors: FieldError[] } {
  const errors: FieldError[] = [];
  const criteria = rows.map((r, i) => ({ name: r.name, ...parseCriteria(r, `responses.${i}`, errors) }));
  return { criteria, errors };
}

function SolutionTable({ s, caption }: { s: Solution; caption: string }) {
  const rows = [
    ...Object.entries(s.factors).map(([k, v]) => ({ k, kind: "factor", value: v, lo: null as number | null, hi: null as number | null, d: null as number | null })),
    ...Object.entries(s.predictions).map(([k, p]) => ({ k, kind: "prediction", value: p.value, lo: p.pi_low, hi: p.pi_high, d: p.desirability })),
  ];
  const cols: Column<(typeof rows)[number]>[] = [
    { key: "k", label: "Name", value: (r) => r.k },
    { key: "kind", label: "Kind", value: (r) => r.kind },
    { key: "value", label: "Value", value: (r) => r.value, numeric: true, render: (r) => num(r.value, 5) },
    { key: "lo", label: "95% PI low", value: (r) => r.lo, numeric: true, render: (r) => num(r.lo) },
    { key: "hi", label: "95% PI high", value: (r) => r.hi, numeric: true, render: (r) => num(r.hi) },
    { key: "d", label: "Desirability", value: (r) => r.d, numeric: true, render: (r) => num(r.d, 3) },
  ];
  return <DataTable caption={caption} columns={cols} rows={rows} rowKey={(r) => `${r.kind}-${r.k}`} />;
}

const RULES: Record<string, string> = {
  pseudo_weights: "the point whose place between each objective's best and worst on the front best matches the weights (the study's compromise weights, else the responses' importances)",
  asf: "the minimum of the achievement scalarising function, the objectives normalised over the front and weighted as for pseudo_weights",
  knee: "the point of highest trade-off on the front, whatever the weights",
};

/** The heading says which optimum it is: the desirability search's maximum of D, or the
 * setting NSGA-II's compromise rule picked from the front (not the front's highest D). */
export function optimumHeading(doc: AnalysisDoc, opt: Solution): string {
  const d = opt.desirability != null ? `: desirability D ${num(opt.desirability, 3)}` : "";
  if (doc.method === "nsga2") return `Optimum (NSGA-II compromise, ${doc.compromise_rule ?? "rule not given"} rule)${d}`;
  return `Optimum (highest desirability)${d}`;
}

/** Under NSGA-II: how the compromise was chosen, and how many front points have a higher D. */
function compromiseNote(doc: AnalysisDoc, opt: Solution): string {
  const rule = doc.compromise_rule ?? "";
  const how = RULES[rule] ? `${rule}: ${RULES[rule]}` : rule || "rule not given";
  const n = doc.pareto?.length ?? 0;
  const higher = (doc.solutions ?? []).slice(1).filter((s) => s.desirability != null && opt.desirability != null && s.desirability > opt.desirability);
  const best = higher.length ? Math.max(...higher.map((s) => s.desirability as number)) : null;
  return (
    `NSGA-II found ${n} Pareto-optimal settings; the optimum is the compromise its rule picks from them (${how}), not the point of highest desirability.` +
    (best !== null
      ? ` ${higher.length} of the points listed below have a higher D (up to ${num(best, 3)}); to take the highest D, re-optimise with the desirability method.`
      : "")
  );
}

const solutionsTitle = (nsga: boolean) => (nsga ? "The compromise, then the Pareto points of highest desirability" : "Top solutions, by desirability");

/** A listed solution: the optimum / compromise, or (NSGA-II) which point of the front it is. */
function solutionKind(doc: AnalysisDoc, s: Solution, i: number): string {
  if (doc.method !== "nsga2") return i === 0 ? "optimum" : "local optimum";
  const at = (doc.pareto ?? []).findIndex((p) => Object.entries(s.factors_coded).every(([k, v]) => Math.abs((p.factors_coded[k] ?? NaN) - v) < 1e-9));
  const point = at >= 0 ? `Pareto point ${at + 1}` : "Pareto point";
  return i === 0 ? `compromise (${point})` : point;
}

function Optimum({ study, doc }: { study: StudyOut; doc: AnalysisDoc }) {
  const original = useMemo(() => (study.document.responses ?? []) as Resp[], [study.document.responses]);
  const [typed, setTyped] = useState<CriterionText[]>(() => criteriaText(original));
  const { criteria, errors: critErrors } = useMemo(() => readCriteria(typed), [typed]);
  const originalOptimizer = useMemo(() => optimizerForm(study.document.optimizer), [study.document.optimizer]);
  const [optimizer, setOptimizer] = useState<OptimizerForm>(originalOptimizer);
  const optErrors = optimizerErrors(optimizer);
  const [picked, setPicked] = useState<number | null>(null);
  const qc = useQueryClient();
  const reoptimise = useMutation({
    mutationFn: async ({ rs, o }: { rs: Resp[]; o: OptimizerForm }) =>
      unwrap(
        await api.POST("/studies/{study_id}/criteria", {
          params: { path: { study_id: study.id } },
          body: {
            optimizer: optimizerChange(o),
            // a cleared limit is sent as null (cleared); weight and importance are kept when blank
            responses: rs.map((c) => ({
              name: c.name,
              goal: (c.goal ?? "none") as "none",
              lower: c.lower ?? null,
              upper: c.upper ?? null,
              target: c.target ?? null,
              weight: c.weight ?? null,
              importance: c.importance ?? null,
            })),
          },
        }),
      ),
    onSuccess: (s) => {
      setPicked(null); // a new front: the old point's number means another point
      setTyped(criteriaText(s.document.responses as Resp[])); // as the API stored them
      qc.setQueryData(["study", study.id], s);
      qc.invalidateQueries({ queryKey: ["analysis", study.id] });
      qc.invalidateQueries({ queryKey: ["studies"] });
    },
  });
  const changed =
    JSON.stringify(typed) !== JSON.stringify(criteriaText(original)) || JSON.stringify(optimizer) !== JSON.stringify(originalOptimizer);
  // where each error goes: the form's own, else the API's when it disagrees (its field, e.g.
  // responses.0.upper, or responses.0 for the response as a whole), beside that field
  const apiErr = reoptimise.error instanceof ApiError && reoptimise.error.field ? reoptimise.error : null;
  const critShown = typed.flatMap((_, i) => [`responses.${i}`, ...["goal", ...CRITERIA_KEYS].map((k) => `responses.${i}.${k}`)]);
  const apiPlace = apiErr ? placeError(apiErr.field, critShown) : "";
  const critErrAt = (path: string): FieldError[] => [
    ...critErrors.filter((e) => e.field === path),
    ...(apiErr && apiPlace === path ? [{ field: path, message: apiErr.message, hint: apiErr.hint }] : []),
  ];
  const critMsg = (path: string) => {
    const es = critErrAt(path);
    return es.length ? (
      <span id={`crit-${path.replace(/\./g, "-")}-error`} className="field-error" role="alert">
        {es.map((e, i) => (
          <span key={i}>
            {e.message}
            {e.hint ? <span className="hint"> ({e.hint})</span> : null}
          </span>
        ))}
      </span>
    ) : null;
  };
  const opt = doc.optimum;
  const nsga = doc.method === "nsga2";
  const names = useMemo(() => Object.keys(doc.responses), [doc.responses]);

  // the front over the first two responses (trace 0, one marker per point in the API's
  // order), the compromise starred (trace 1) and the picked point ringed (trace 2)
  const pareto = useMemo(() => {
    if (!doc.pareto || doc.pareto.length === 0 || names.length < 2) return null;
    const [a, b] = names;
    const at = picked !== null ? doc.pareto[picked] : undefined;
    return {
      data: [
        { type: "scatter", mode: "markers", x: doc.pareto.map((p) => p.predictions[a]), y: doc.pareto.map((p) => p.predictions[b]), name: "Pareto set", marker: { color: "#0b5cad" }, customdata: doc.pareto.map((_, i) => i + 1), hovertemplate: `point %{customdata}<br>${plotText(a)} %{x:.4g}<br>${plotText(b)} %{y:.4g}<extra></extra>` },
        ...(opt ? [{ type: "scatter", mode: "markers", x: [opt.predictions[a]?.value], y: [opt.predictions[b]?.value], name: `compromise (${doc.compromise_rule ?? ""})`, marker: { color: "#a4161a", size: 14, symbol: "star" }, hoverinfo: "skip" }] : []),
        ...(at ? [{ type: "scatter", mode: "markers", x: [at.predictions[a]], y: [at.predictions[b]], name: `picked: point ${picked! + 1}`, marker: { color: "rgba(0,0,0,0)", size: 18, line: { color: "#e07a00", width: 3 } }, hoverinfo: "skip" }] : []),
      ],
      layout: { title: { text: "Pareto front (click a point)" }, xaxis: { title: { text: plotText(a) } }, yaxis: { title: { text: plotText(b) } } },
    };
  }, [doc, opt, names, picked]);
  const pickOnPlot = useCallback((p: { curveNumber: number; pointIndex: number }) => {
    if (p.curveNumber === 0) setPicked(p.pointIndex);
  }, []);

  // D over two factors, the others at the optimum, for the criteria as edited
  const factors = useMemo(() => (study.document.factors ?? []) as FactorDoc[], [study.document.factors]);
  const [dx, setDx] = useState(factors[0]?.name);
  const [dy, setDy] = useState(factors[1]?.name);
  const dmap = useMemo(() => {
    const fx = factors.find((f) => f.name === dx);
    const fy = factors.find((f) => f.name === dy);
    if (!opt || !fx || !fy || fx === fy) return null;
    const models = criteria.map((c) => (doc.responses[c.name] ? modelOf(doc.responses[c.name], factors) : null));
    const observed = criteria.map((c) => {
      const ys = (doc.responses[c.name]?.diagnostics ?? []).map((d) => d.actual);
      return [Math.min(...ys), Math.max(...ys)] as [number, number];
    });
    const imp = criteria.map((c) => c.importance ?? 3);
    const D = {
      predict: (x: Record<string, number>) =>
        overall(criteria.map((c, i) => (models[i] ? individual(models[i]!.predict(x), { ...c, weight_upper: original[i]?.weight_upper as number | null | undefined }, observed[i]) : null)), imp),
    };
    const { xs, z } = grid(D, fx.name, fy.name, opt.factors_coded, 41);
    return {
      data: [
        { type: "contour", x: xs.map((c) => toActual(fx, c)), y: xs.map((c) => toActual(fy, c)), z, zmin: 0, zmax: 1, colorscale: "Viridis", contours: { showlabels: true }, hovertemplate: `${fx.name} %{x:.4g}<br>${fy.name} %{y:.4g}<br>D %{z:.3f}<extra></extra>` },
        { type: "scatter", mode: "markers", x: [opt.factors[fx.name]], y: [opt.factors[fy.name]], marker: { color: "#a4161a", size: 14, symbol: "star" }, name: "optimum", hoverinfo: "skip" },
      ],
      layout: { title: { text: "Desirability (criteria as edited below)" }, xaxis: { title: { text: fx.name } }, yaxis: { title: { text: fy.name } }, showlegend: false },
    };
  }, [criteria, original, doc, opt, factors, dx, dy]);

  const setField = (i: number, key: "goal" | (typeof CRITERIA_KEYS)[number], raw: string) => {
    if (reoptimise.error) reoptimise.reset(); // the API's answer was to the criteria as they were
    setTyped((c) => c.map((r, j) => (j === i ? { ...r, [key]: raw } : r)));
  };
  const cell = (i: number, key: (typeof CRITERIA_KEYS)[number], label: string) => {
    const path = `responses.${i}.${key}`;
    const has = critErrAt(path).length > 0;
    return (
      <div className={`field ${has ? "has-error" : ""}`}>
        <label htmlFor={`crit-${i}-${key}`}>{label}</label>
        <input
          id={`crit-${i}-${key}`}
          inputMode="decimal"
          value={typed[i][key]}
          aria-invalid={has || undefined}
          aria-describedby={has ? `crit-${path.replace(/\./g, "-")}-error` : undefined}
          onChange={(e) => setField(i, key, e.target.value)}
        />
        {critMsg(path)}
      </div>
    );
  };

  return (
    <section>
      {doc.warnings && doc.warnings.length > 0 && (
        <ul className="warnings" aria-label="Warnings">
          {doc.warnings.map((w, i) => <li key={i}>{w}</li>)}
        </ul>
      )}
      {opt ? (
        <>
          <h2>{optimumHeading(doc, opt)}</h2>
          {nsga && (
            <p data-testid="compromise-note">
              {compromiseNote(doc, opt)}
            </p>
          )}
          <div data-testid="optimum">
            <SolutionTable s={opt} caption={nsga ? "Optimum: the NSGA-II compromise" : "Optimum"} />
          </div>
        </>
      ) : (
        <p className="muted">No optimum: no response has a goal.</p>
      )}
      {doc.solutions && doc.solutions.length > 1 && (
        <>
          <h3>{solutionsTitle(nsga)}</h3>
          <p className="muted" data-testid="solutions-note">
            {nsga
              ? `Row 1 is the compromise shown above (chosen by the ${doc.compromise_rule ?? "study's"} rule, whatever its D); rows 2 to ${doc.solutions.length} are the other points of the Pareto front with the highest overall desirability D, highest first. D, as in the heading, is the importance-weighted geometric mean of the responses' desirabilities.`
              : `Ranked by overall desirability D (the importance-weighted geometric mean of the responses' desirabilities), highest first: row 1 is the optimum above; the others are the next best distinct local optima of D the multi-start search found.`}
          </p>
          <DataTable
            caption={solutionsTitle(nsga)}
            rows={doc.solutions.map((s, i) => ({ ...s, i }))}
            rowKey={(s) => s.i}
            columns={[
              { key: "i", label: "#", value: (s) => s.i + 1, numeric: true },
              { key: "what", label: "What", value: (s) => solutionKind(doc, s, s.i) },
              ...Object.keys(doc.solutions[0].factors).map((f) => ({ key: f, label: f, value: (s: Solution) => s.factors[f], numeric: true, render: (s: Solution) => num(s.factors[f], 5) })),
              ...names.map((n) => ({ key: `p-${n}`, label: n, value: (s: Solution) => s.predictions[n]?.value ?? null, numeric: true, render: (s: Solution) => num(s.predictions[n]?.value, 5) })),
              { key: "d", label: "Desirability D", value: (s) => s.desirability ?? null, numeric: true, render: (s) => num(s.desirability, 3) },
            ]}
          />
        </>
      )}
      {pareto && doc.pareto && (
        <>
          <h3>Pareto front</h3>
          <p className="muted">
            {doc.pareto.length} points found by NSGA-II; the star is the compromise the optimum above shows
            ({doc.compromise_rule ?? "rule not given"}). Click a point, or pick it from the list, to see its setting.
          </p>
          <Plot label="Pareto front" data={pareto.data} layout={pareto.layout} onClick={pickOnPlot} />
          <label htmlFor="pareto-pick">Pareto point</label>{" "}
          <select id="pareto-pick" value={picked ?? ""} onChange={(e) => setPicked(e.target.value === "" ? null : Number(e.target.value))}>
            <option value="">(none)</option>
            {doc.pareto.map((_, i) => <option key={i} value={i}>point {i + 1}</option>)}
          </select>
          {picked !== null && doc.pareto[picked] && (
            <SolutionTable
              caption={`Pareto point ${picked + 1}`}
              s={{ factors: doc.pareto[picked].factors, factors_coded: doc.pareto[picked].factors_coded, predictions: Object.fromEntries(Object.entries(doc.pareto[picked].predictions).map(([k, v]) => [k, { value: v, pi_low: null, pi_high: null, ci_low: null, ci_high: null, desirability: null }])) }}
            />
          )}
        </>
      )}
      {dmap && (
        <>
          <h3>Desirability contour</h3>
          <div className="row">
            {[["d-x", "X axis", dx, setDx], ["d-y", "Y axis", dy, setDy]].map(([id, label, value, set]) => (
              <div className="field" key={id as string}>
                <label htmlFor={id as string}>{label as string}</label>
                <select id={id as string} value={value as string} onChange={(e) => (set as (v: string) => void)(e.target.value)}>
                  {factors.map((f) => <option key={f.name}>{f.name}</option>)}
                </select>
              </div>
            ))}
          </div>
          <Plot label="Desirability contour over two factors, the others at the optimum" data={dmap.data} layout={dmap.layout} height={420} />
        </>
      )}
      <Confirmation study={study} />
      <h2>Criteria</h2>
      <p className="muted">
        Change the goals and limits, then re-optimise: the study keeps these criteria and is analysed again from its runs
        (none is repeated). To keep the old criteria too, clone the study instead.
      </p>
      <form
        onSubmit={(e) => {
          e.preventDefault();
          if (optErrors.length === 0 && critErrors.length === 0) reoptimise.mutate({ rs: criteria, o: optimizer });
        }}
      >
        {typed.map((c, i) => (
          <fieldset key={c.name}>
            <legend>{c.name}</legend>
            {critMsg(`responses.${i}`)}
            <div className="row">
              <div className="field">
                <label htmlFor={`crit-${i}-goal`}>Goal</label>
                <select id={`crit-${i}-goal`} value={c.goal} onChange={(e) => setField(i, "goal", e.target.value)}>
                  {GOALS.map((g) => <option key={g}>{g}</option>)}
                </select>
                {critMsg(`responses.${i}.goal`)}
              </div>
              {cell(i, "lower", "Lower")}
              {cell(i, "upper", "Upper")}
              {c.goal === "target" && cell(i, "target", "Target")}
              {cell(i, "weight", "Weight")}
              {cell(i, "importance", "Importance")}
            </div>
          </fieldset>
        ))}
        <fieldset>
          <legend>Optimizer</legend>
          <div className="row">
            <div className="field">
              <label htmlFor="opt-method">Method</label>
              <select id="opt-method" value={optimizer.method} onChange={(e) => setOptimizer({ ...optimizer, method: e.target.value as OptimizerForm["method"] })}>
                <option value="desirability">desirability</option>
                <option value="nsga2">NSGA-II (Pareto front)</option>
              </select>
            </div>
            {optimizer.method === "nsga2" && (
              <>
                {(["population", "generations"] as const).map((k) => {
                  const err = optErrors.find((e) => e.key === k);
                  return (
                    <div className={`field ${err ? "has-error" : ""}`} key={k}>
                      <label htmlFor={`opt-${k}`}>{k === "population" ? "Population" : "Generations"}</label>
                      <input
                        id={`opt-${k}`}
                        inputMode="numeric"
                        value={optimizer[k]}
                        aria-invalid={err ? true : undefined}
                        aria-describedby={err ? `opt-${k}-error` : undefined}
                        onChange={(e) => setOptimizer({ ...optimizer, [k]: e.target.value })}
                      />
                      {err && (
                        <span id={`opt-${k}-error`} className="field-error" role="alert">
                          {err.message}
                        </span>
                      )}
                    </div>
                  );
                })}
                <div className="field">
                  <label htmlFor="opt-compromise">Compromise</label>
                  <select id="opt-compromise" value={optimizer.compromise} onChange={(e) => setOptimizer({ ...optimizer, compromise: e.target.value as OptimizerForm["compromise"] })}>
                    {COMPROMISES.map((c) => <option key={c}>{c}</option>)}
                  </select>
                </div>
              </>
            )}
          </div>
        </fieldset>
        {!apiPlace && <ErrorText error={reoptimise.error} />}
        {study.state === "analysing" && <p role="status">Re-optimising…</p>}
        <button type="submit" disabled={!changed || optErrors.length > 0 || critErrors.length > 0 || reoptimise.isPending || study.state === "analysing"}>
          Re-optimise with these criteria
        </button>
      </form>
    </section>
  );
}
