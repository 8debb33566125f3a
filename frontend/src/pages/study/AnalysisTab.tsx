// Analysis per response: fit summary, ANOVA (significant terms marked), fit statistics,
// coefficients, equations, diagnostics plots, the API's warnings.
import { useMemo, useState } from "react";
import type { StudyOut } from "../../api/client";
import { type Column, DataTable } from "../../components/DataTable";
import { ErrorText } from "../../components/ErrorText";
import { num, pValue } from "../../format";
import { type AnalysisDoc, type BoxCox, type ResponseAnalysis, type Row, boxcoxInterval, studentisedPoints } from "../../model/analysis";
import { normalScores } from "../../model/stats";
import { Plot } from "../../plots/Plot";
import type { AnalysisQuery } from "./useAnalysis";

export const ALPHA = 0.05;

export function AnalysisState({ analysis, children }: { analysis: AnalysisQuery; children: (doc: AnalysisDoc) => React.ReactNode }) {
  if (analysis.error) return <ErrorText error={analysis.error} />;
  if (analysis.isLoading) return <p>Loading…</p>;
  const a = analysis.data;
  if (!a) return <p className="muted">No analysis yet: it runs when the study's runs have finished.</p>;
  if (a.status !== "ok" || !a.result) {
    return a.error ? (
      <p className="error" role="alert">The analysis failed: {String((a.error as { message?: string }).message ?? JSON.stringify(a.error))}</p>
    ) : (
      <p className="muted">The analysis is {a.status}…</p>
    );
  }
  return <>{children(a.result as unknown as AnalysisDoc)}</>;
}

export function ResponsePicker({ names, value, onChange, id }: { names: string[]; value: string; onChange: (v: string) => void; id: string }) {
  return (
    <div className="field">
      <label htmlFor={id}>Response</label>
      <select id={id} value={value} onChange={(e) => onChange(e.target.value)}>
        {names.map((n) => <option key={n}>{n}</option>)}
      </select>
    </div>
  );
}

const rowCols = (keys: [string, string, "p" | "n" | "s"][]): Column<Row>[] =>
  keys.map(([k, label, kind]) => ({
    key: k,
    label,
    numeric: kind !== "s",
    value: (r: Row) => r[k] as number | string | null,
    render: (r: Row) => (kind === "p" ? pValue(r[k] as number) : kind === "n" ? num(r[k] as number) : String(r[k] ?? "–")),
  }));

export function AnalysisTab({ analysis }: { study: StudyOut; analysis: AnalysisQuery }) {
  return <AnalysisState analysis={analysis}>{(doc) => <AnalysisView doc={doc} />}</AnalysisState>;
}

function AnalysisView({ doc }: { doc: AnalysisDoc }) {
  const names = Object.keys(doc.responses);
  const [name, setName] = useState(names[0]);
  const r = doc.responses[name] ?? doc.responses[names[0]];
  return (
    <section>
      <div className="row">
        <ResponsePicker id="analysis-response" names={names} value={r.response} onChange={setName} />
      </div>
      <ResponseView r={r} />
    </section>
  );
}

function ResponseView({ r }: { r: ResponseAnalysis }) {
  const anovaCols: Column<Row>[] = [
    {
      key: "source",
      label: "Source",
      value: (x) => x.source as string,
      render: (x) => {
        const p = x.p as number | null;
        const term = !["Model", "Residual", "Lack of Fit", "Pure Error", "Cor Total", "Block"].includes(String(x.source));
        const sig = p !== null && p < ALPHA;
        return term && sig ? <span className="sig" title={`p < ${ALPHA}`}>{String(x.source)} ✱ significant</span> : String(x.source);
      },
    },
    ...rowCols([["sum_sq", "Sum of squares", "n"], ["df", "df", "n"], ["mean_sq", "Mean square", "n"], ["f", "F", "n"], ["p", "p", "p"]]),
  ];
  const coefCols: Column<Row>[] = rowCols([["term", "Term", "s"], ["estimate", "Estimate (coded)", "n"], ["se", "Std error", "n"], ["ci_low", "95% CI low", "n"], ["ci_high", "95% CI high", "n"], ["vif", "VIF", "n"]]);
  const fitRows: Row[] = Object.entries(r.fit).map(([k, v]) => ({ statistic: k, value: v }));
  const fitCols = rowCols([["statistic", "Statistic", "s"], ["value", "Value", "n"]]);
  return (
    <>
      <h2>
        {r.response} {r.unit ? <span className="muted">({r.unit})</span> : null}
      </h2>
      <p>
        {r.model.order} model on {r.n_runs} runs{r.model.transform !== "none" ? `, ${r.model.transform} transform (λ ${num(r.model.lambda)})` : ""}
        {r.model.removed_terms.length ? `; removed: ${r.model.removed_terms.join(", ")}` : ""}.
      </p>
      {r.warnings.length > 0 && (
        <ul className="warnings" aria-label="Warnings">
          {r.warnings.map((w, i) => <li key={i}>{w.message}</li>)}
        </ul>
      )}
      <h3>Fit summary</h3>
      <p>Suggested order: <strong>{r.fit_summary.suggested}</strong></p>
      <DataTable caption="Sequential model sum of squares" columns={[...rowCols([["source", "Source", "s"], ["sum_sq", "Sum of squares", "n"], ["df", "df", "n"], ["mean_sq", "Mean square", "n"], ["f", "F", "n"], ["p", "p", "p"], ["aliased", "Aliased", "s"]])]} rows={r.fit_summary.sequential} rowKey={(x) => String(x.source)} />
      <DataTable caption="Model summary statistics" columns={rowCols([["source", "Order", "s"], ["std_dev", "Std dev", "n"], ["r2", "R²", "n"], ["adj_r2", "Adj R²", "n"], ["pred_r2", "Pred R²", "n"], ["press", "PRESS", "n"], ["aliased", "Aliased", "s"]])} rows={r.fit_summary.model_summary} rowKey={(x) => String(x.source)} />
      <h3>ANOVA</h3>
      <p className="muted">Terms with p &lt; {ALPHA} are marked ✱ significant.</p>
      <DataTable caption={`ANOVA for ${r.response}`} columns={anovaCols} rows={r.anova} rowKey={(x) => String(x.source)} />
      <h3>Fit statistics</h3>
      <DataTable caption="Fit statistics" columns={fitCols} rows={fitRows} rowKey={(x) => String(x.statistic)} />
      <h3>Coefficients</h3>
      <DataTable caption="Coefficients in coded units" columns={coefCols} rows={r.coefficients as unknown as Row[]} rowKey={(x) => String(x.term)} />
      <h3>Equations</h3>
      <p className="muted">Coded factors</p>
      <pre>{r.equation_coded}</pre>
      <p className="muted">Actual factors</p>
      <pre>{r.equation_actual}</pre>
      <h3>Diagnostics</h3>
      <Diagnostics r={r} />
    </>
  );
}

export function Diagnostics({ r }: { r: ResponseAnalysis }) {
  const { undefinedRuns, plots } = useMemo(() => {
    const d = r.diagnostics;
    const { points, undefinedRuns } = studentisedPoints(d);
    const sorted = points.map((p) => p.t).sort((a, b) => a - b);
    const scores = normalScores(sorted.length);
    const lim = r.diagnostics_limits;
    const pts = { mode: "markers", type: "scatter", marker: { color: "#0b5cad" } };
    const limitLines = (x0: number, x1: number, y: number | null) =>
      y === null ? [] : [y, -y].map((v) => ({ x: [x0, x1], y: [v, v], mode: "lines", type: "scatter", line: { color: "#a4161a", dash: "dash" }, showlegend: false }));
    const runOrder = d.map((_, i) => i + 1);
    const axis = (x: string, y: string, title: string) => ({ title: { text: title }, xaxis: { title: { text: x } }, yaxis: { title: { text: y } }, showlegend: false });
    const lo = Math.min(...d.map((x) => Math.min(x.actual, x.predicted)));
    const hi = Math.max(...d.map((x) => Math.max(x.actual, x.predicted)));
    const runText = points.map((p) => `run ${p.run}`);
    const plots = [
      { label: "Normal plot of residuals", data: [{ ...pts, x: sorted, y: scores }], layout: axis("Externally studentised residual", "Normal score", "Normal plot of residuals") },
      { label: "Residuals vs predicted", data: [{ ...pts, x: points.map((p) => p.predicted), y: points.map((p) => p.t), text: runText }, ...limitLines(Math.min(...d.map((x) => x.predicted)), Math.max(...d.map((x) => x.predicted)), lim.outlier_t)], layout: axis("Predicted", "Externally studentised residual", "Residuals vs predicted") },
      { label: "Residuals vs run order", data: [{ ...pts, mode: "lines+markers", x: points.map((p) => p.order), y: points.map((p) => p.t), text: runText }, ...limitLines(1, d.length, lim.outlier_t)], layout: axis("Run order", "Externally studentised residual", "Residuals vs run") },
      { label: "Predicted vs actual", data: [{ ...pts, x: d.map((x) => x.actual), y: d.map((x) => x.predicted), text: d.map((x) => `run ${x.run}`) }, { x: [lo, hi], y: [lo, hi], mode: "lines", type: "scatter", line: { color: "#555d66" } }], layout: axis("Actual", "Predicted", "Predicted vs actual") },
      { label: "Cook's distance", data: [{ type: "bar", x: runOrder, y: d.map((x) => x.cooks_distance), marker: { color: "#0b5cad" } }, ...(lim.cooks === null ? [] : [{ x: [0.5, d.length + 0.5], y: [lim.cooks, lim.cooks], mode: "lines", type: "scatter", line: { color: "#a4161a", dash: "dash" } }])], layout: axis("Run order", "Cook's distance", "Cook's distance") },
      ...(r.boxcox ? [boxcoxPlot(r.boxcox)] : []),
    ];
    return { undefinedRuns, plots };
  }, [r]);
  const bc = r.boxcox;
  return (
    <>
      {undefinedRuns.length > 0 && (
        <p className="muted" data-testid="undefined-residuals">
          Externally studentised residual undefined (leverage 1, or no residual degrees of freedom left without the run), not plotted: run{undefinedRuns.length > 1 ? "s" : ""}{" "}
          {undefinedRuns.join(", ")}.
        </p>
      )}
      <div className="plots">
        {plots.map((p) => <Plot key={p.label} label={p.label} data={p.data} layout={p.layout} />)}
      </div>
      {bc && (
        <p className="muted" data-testid="boxcox-summary">
          {boxcoxSummary(bc)}
        </p>
      )}
    </>
  );
}

/** The Box-Cox result in a sentence, what an open end of the interval means included. */
function boxcoxSummary(b: BoxCox): string {
  const lams = b.curve.lambda;
  const open = b.ci_low === null || b.ci_high === null;
  const searched = `${num(Math.min(...lams))} to ${num(Math.max(...lams))}`;
  return (
    `Box-Cox: best λ ${num(b.best_lambda)}, 95% CI for λ ${boxcoxInterval(b, num)}, current λ ${num(b.current_lambda)}` +
    (open ? ` (an end marked open: the interval reaches past the λ searched, ${searched})` : "") +
    "." +
    (b.note ? ` ${b.note}.` : "")
  );
}

/** The Box-Cox curve with the current λ (solid) and the interval's ends (dashed; an open end
 * has no line, the title says so). */
function boxcoxPlot(b: BoxCox) {
  const ends = [b.ci_low, b.ci_high].filter((v): v is number => v !== null);
  const vline = (x: number, color: string, dash?: string) => ({ type: "line", x0: x, x1: x, yref: "paper", y0: 0, y1: 1, line: { color, ...(dash ? { dash } : {}) } });
  return {
    label: "Box-Cox",
    data: [{ type: "scatter", mode: "lines", x: b.curve.lambda, y: b.curve.ln_residual_ss, marker: { color: "#0b5cad" } }],
    layout: {
      title: { text: `Box-Cox (best λ ${num(b.best_lambda)}; λ CI: ${boxcoxInterval(b, num)})`, font: { size: 13 } },
      xaxis: { title: { text: "Lambda" } },
      yaxis: { title: { text: "ln(residual SS)" } },
      showlegend: false,
      shapes: [vline(b.current_lambda, "#1a7f37"), ...ends.map((x) => vline(x, "#a4161a", "dash"))],
    },
  };
}
