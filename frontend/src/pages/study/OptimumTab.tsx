// The optimum: the chosen setting with its prediction intervals, the top solutions, the
// Pareto front when the study used NSGA-II (any point pickable), and the criteria, editable.
// The API re-optimises a study's document, not a request's criteria, so new criteria run
// as a clone of the study with them (the runs are repeated; a surrogate takes seconds).
import { useMemo, useState } from "react";
import type { StudyOut } from "../../api/client";
import { useStudyActions } from "../../api/studies";
import { type Column, DataTable } from "../../components/DataTable";
import { ErrorText } from "../../components/ErrorText";
import { num } from "../../format";
import type { AnalysisDoc, Solution } from "../../model/analysis";
import { GOALS } from "../../model/studyForm";
import { Plot } from "../../plots/Plot";
import { navigate } from "../../router";
import { AnalysisState } from "./AnalysisTab";
import type { AnalysisQuery } from "./useAnalysis";

export function OptimumTab({ study, analysis }: { study: StudyOut; analysis: AnalysisQuery }) {
  return <AnalysisState analysis={analysis}>{(doc) => <Optimum study={study} doc={doc} />}</AnalysisState>;
}

type Resp = { name: string; goal?: string; lower?: number | null; upper?: number | null; target?: number | null; weight?: number; importance?: number } & Record<string, unknown>;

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

function Optimum({ study, doc }: { study: StudyOut; doc: AnalysisDoc }) {
  const original = (study.document.responses ?? []) as Resp[];
  const [criteria, setCriteria] = useState<Resp[]>(() => structuredClone(original));
  const [picked, setPicked] = useState<number | null>(null);
  const { clone } = useStudyActions();
  const changed = JSON.stringify(criteria) !== JSON.stringify(original);
  const opt = doc.optimum;
  const names = Object.keys(doc.responses);

  const pareto = useMemo(() => {
    if (!doc.pareto || doc.pareto.length === 0 || names.length < 2) return null;
    const [a, b] = names;
    return {
      data: [
        { type: "scatter", mode: "markers", x: doc.pareto.map((p) => p.predictions[a]), y: doc.pareto.map((p) => p.predictions[b]), name: "Pareto set", marker: { color: "#0b5cad" } },
        ...(opt ? [{ type: "scatter", mode: "markers", x: [opt.predictions[a]?.value], y: [opt.predictions[b]?.value], name: `compromise (${doc.compromise_rule ?? ""})`, marker: { color: "#a4161a", size: 14, symbol: "star" } }] : []),
      ],
      layout: { title: { text: "Pareto front (click a point)" }, xaxis: { title: { text: a } }, yaxis: { title: { text: b } } },
    };
  }, [doc, opt, names]);

  const setField = (i: number, key: string, raw: string) => {
    setCriteria((c) => {
      const next = structuredClone(c);
      if (key === "goal") next[i].goal = raw;
      else if (raw.trim() === "") delete next[i][key];
      else next[i][key] = Number(raw);
      return next;
    });
  };
  const cell = (i: number, key: string, label: string) => (
    <div className="field">
      <label htmlFor={`crit-${i}-${key}`}>{label}</label>
      <input id={`crit-${i}-${key}`} inputMode="decimal" value={criteria[i][key] === undefined || criteria[i][key] === null ? "" : String(criteria[i][key])} onChange={(e) => setField(i, key, e.target.value)} />
    </div>
  );

  return (
    <section>
      {doc.warnings && doc.warnings.length > 0 && (
        <ul className="warnings" aria-label="Warnings">
          {doc.warnings.map((w, i) => <li key={i}>{w}</li>)}
        </ul>
      )}
      {opt ? (
        <>
          <h2>
            Optimum ({doc.method ?? "desirability"}){opt.desirability != null ? `: desirability ${num(opt.desirability, 3)}` : ""}
          </h2>
          <div data-testid="optimum">
            <SolutionTable s={opt} caption="Optimum" />
          </div>
        </>
      ) : (
        <p className="muted">No optimum: no response has a goal.</p>
      )}
      {doc.solutions && doc.solutions.length > 1 && (
        <>
          <h3>Top solutions</h3>
          <DataTable
            caption="Top solutions"
            rows={doc.solutions.map((s, i) => ({ ...s, i }))}
            rowKey={(s) => s.i}
            columns={[
              { key: "i", label: "#", value: (s) => s.i + 1, numeric: true },
              ...Object.keys(doc.solutions[0].factors).map((f) => ({ key: f, label: f, value: (s: Solution) => s.factors[f], numeric: true, render: (s: Solution) => num(s.factors[f], 5) })),
              ...names.map((n) => ({ key: `p-${n}`, label: n, value: (s: Solution) => s.predictions[n]?.value ?? null, numeric: true, render: (s: Solution) => num(s.predictions[n]?.value, 5) })),
              { key: "d", label: "Desirability", value: (s) => s.desirability ?? null, numeric: true, render: (s) => num(s.desirability, 3) },
            ]}
          />
        </>
      )}
      {pareto && doc.pareto && (
        <>
          <Plot label="Pareto front" data={pareto.data} layout={pareto.layout} onClick={(p) => p.curveNumber === 0 && setPicked(p.pointIndex)} />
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
      <h2>Criteria</h2>
      <p className="muted">Change the goals and limits, then re-optimise: the study is cloned with these criteria and analysed again.</p>
      <form
        onSubmit={(e) => {
          e.preventDefault();
          clone.mutate({ id: study.id, changes: { responses: criteria } }, { onSuccess: (n) => navigate({ page: "study", id: n.id, tab: "optimum" }) });
        }}
      >
        {criteria.map((c, i) => (
          <fieldset key={c.name}>
            <legend>{c.name}</legend>
            <div className="row">
              <div className="field">
                <label htmlFor={`crit-${i}-goal`}>Goal</label>
                <select id={`crit-${i}-goal`} value={c.goal ?? "none"} onChange={(e) => setField(i, "goal", e.target.value)}>
                  {GOALS.map((g) => <option key={g}>{g}</option>)}
                </select>
              </div>
              {cell(i, "lower", "Lower")}
              {cell(i, "upper", "Upper")}
              {c.goal === "target" && cell(i, "target", "Target")}
              {cell(i, "weight", "Weight")}
              {cell(i, "importance", "Importance")}
            </div>
          </fieldset>
        ))}
        <ErrorText error={clone.error} />
        <button type="submit" disabled={!changed || clone.isPending}>
          Re-optimise with these criteria
        </button>
      </form>
    </section>
  );
}
