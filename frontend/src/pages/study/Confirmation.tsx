// Confirmation against measured data: a data set uploaded to the study (runs near or at the
// optimum) against the models' prediction intervals at its settings. Every number is the
// API's (GET /studies/{id}/measurements/{mid}/confirmation, computed by the solver's
// confirmation check, as `demdoe confirm` does it); nothing is computed here.
import { useQuery } from "@tanstack/react-query";
import { useState } from "react";
import { type StudyOut, api, unwrap } from "../../api/client";
import { type Column, DataTable } from "../../components/DataTable";
import { ErrorText } from "../../components/ErrorText";
import { num, pValue } from "../../format";

interface Checked {
  value: number;
  measured_n?: number;
  measured_mean?: number;
  measured_std_dev?: number | null;
  measured_pi_low?: number;
  measured_pi_high?: number;
  inside?: boolean;
  p_value?: number;
}

interface Point {
  point: Record<string, number>;
  rows: string[];
  m?: number;
  responses?: Record<string, Checked>;
  error?: { message: string };
}

/** One row per measured setting and response. */
export interface ConfirmRow {
  key: string;
  setting: number;
  point: Record<string, number>;
  response: string;
  c: Checked | null;
  error: string | null;
}

export function confirmRows(points: Point[]): ConfirmRow[] {
  return points.flatMap((p, i): ConfirmRow[] => {
    if (p.error || !p.responses) return [{ key: `${i}`, setting: i + 1, point: p.point, response: "", c: null, error: p.error?.message ?? "" }];
    return Object.entries(p.responses)
      .filter(([, c]) => c.measured_n !== undefined)
      .map(([name, c]) => ({ key: `${i}-${name}`, setting: i + 1, point: p.point, response: name, c, error: null }));
  });
}

export function Confirmation({ study }: { study: StudyOut }) {
  const sets = useQuery({
    queryKey: ["measurements", study.id],
    queryFn: async () => unwrap(await api.GET("/studies/{study_id}/measurements", { params: { path: { study_id: study.id } } })),
  });
  const [chosen, setChosen] = useState("");
  const latest = sets.data?.length ? sets.data[sets.data.length - 1].id : null;
  const mid = chosen ? Number(chosen) : latest;
  const check = useQuery({
    queryKey: ["confirmation", study.id, mid, study.state],
    enabled: mid !== null,
    retry: false,
    queryFn: async () =>
      unwrap(await api.GET("/studies/{study_id}/measurements/{measurement_id}/confirmation", { params: { path: { study_id: study.id, measurement_id: mid! } } })),
  });
  const factors = ((study.document.factors ?? []) as { name: string }[]).map((f) => f.name);
  const pct = check.data ? `${Math.round(check.data.confidence * 100)}%` : "";
  const rows = check.data ? confirmRows(check.data.points as unknown as Point[]) : [];
  const columns: Column<ConfirmRow>[] = [
    { key: "setting", label: "Setting", value: (r) => r.setting, numeric: true },
    ...factors.map((f) => ({ key: `f-${f}`, label: f, value: (r: ConfirmRow) => r.point[f] ?? null, numeric: true, render: (r: ConfirmRow) => num(r.point[f], 5) })),
    { key: "response", label: "Response", value: (r) => r.response },
    { key: "n", label: "Runs measured", value: (r) => r.c?.measured_n ?? null, numeric: true },
    { key: "pred", label: "Prediction", value: (r) => r.c?.value ?? null, numeric: true, render: (r) => num(r.c?.value, 5) },
    { key: "lo", label: `${pct} PI low`, value: (r) => r.c?.measured_pi_low ?? null, numeric: true, render: (r) => num(r.c?.measured_pi_low) },
    { key: "hi", label: `${pct} PI high`, value: (r) => r.c?.measured_pi_high ?? null, numeric: true, render: (r) => num(r.c?.measured_pi_high) },
    { key: "mean", label: "Measured mean", value: (r) => r.c?.measured_mean ?? null, numeric: true, render: (r) => (r.c ? `${num(r.c.measured_mean, 5)}${r.c.measured_std_dev != null ? ` (SD ${num(r.c.measured_std_dev, 3)})` : ""}` : "–") },
    {
      key: "inside",
      label: "Inside the PI?",
      value: (r) => (r.error ? r.error : r.c?.inside ? "inside" : "outside"),
      render: (r) => (r.error ? <span className="error">{r.error}</span> : r.c?.inside ? "✓ inside" : <strong>✗ outside</strong>),
    },
    { key: "p", label: "p (mean = prediction)", value: (r) => r.c?.p_value ?? null, numeric: true, render: (r) => pValue(r.c?.p_value) },
  ];
  return (
    <section aria-labelledby="confirm-h">
      <h2 id="confirm-h">Confirmation against measured data</h2>
      {sets.data && sets.data.length === 0 && <p className="muted">No measured data yet: upload runs made at (or near) the optimum on the Measured data tab.</p>}
      {sets.data && sets.data.length > 0 && (
        <>
          <div className="field">
            <label htmlFor="confirm-set">Measured data set</label>
            <select id="confirm-set" value={chosen} onChange={(e) => setChosen(e.target.value)}>
              <option value="">the latest upload</option>
              {sets.data.map((m) => (
                <option key={m.id} value={String(m.id)}>
                  #{m.id} {m.filename} ({m.n_rows} rows)
                </option>
              ))}
            </select>
          </div>
          <p className="muted">
            Each measured setting (its rows pooled) against the models' {pct} prediction interval for the mean of the runs measured there;
            p is the t test of "the measured mean equals the prediction".
          </p>
          {check.data && (
            <p role="status" data-testid="confirmation-summary">
              {rows.filter((r) => r.c?.inside).length} of {rows.filter((r) => r.c).length} measured means inside their interval (models fitted on{" "}
              {check.data.runs_used} runs).
            </p>
          )}
          {check.data && <DataTable caption="Measured against predicted" columns={columns} rows={rows} rowKey={(r) => r.key} rowClass={(r) => (r.c && !r.c.inside ? "outside" : undefined)} />}
          <ErrorText error={check.error} />
        </>
      )}
      <ErrorText error={sets.error} />
    </section>
  );
}
