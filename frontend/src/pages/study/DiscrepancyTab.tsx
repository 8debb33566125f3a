// Simulation against measurement (docs/discrepancy.md): start an investigation against an
// uploaded measured data set, follow it, and read its demdoe.discrepancy/1 document: the
// detect step per response, the verdict with its candidates, the gap before and after.
// Every investigation of the study is listed (GET /studies/{id}/discrepancies) with its state
// and verdict and a link to its HTML report; the newest (or the one picked) is shown in full.
// Everything shown is the API's; nothing is computed here beyond formatting.
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useEffect, useState } from "react";
import { ApiError, type DiscrepancyOut, type Schemas, type StudyOut, api, download, unwrap } from "../../api/client";
import { type Column, DataTable } from "../../components/DataTable";
import { ErrorText } from "../../components/ErrorText";
import { num, pValue, when } from "../../format";
import {
  type Candidate, type DetectRow, type DiscrepancyDoc, type GapRow, detectRows, gapRows, reasonText, shrinkText, strengthText,
} from "../../model/discrepancy";
import { type FieldError, integer } from "../../model/studyForm";
import { Plot } from "../../plots/Plot";

// waiting: the investigation's own runs are being simulated (it is queued again when they are in)
const ACTIVE = ["queued", "running", "waiting"];

/** The investigation's runs by state, e.g. "12 completed, 4 queued". */
function runsText(runs: Record<string, number>): string {
  return Object.entries(runs)
    .filter(([, n]) => n > 0)
    .map(([state, n]) => `${n} ${state}`)
    .join(", ");
}

type Summary = Schemas["DiscrepancySummary"];

/** What an investigation concluded, in words: "named: straw_ground", or why it failed. */
export function outcomeText(i: Summary): string {
  if (i.state === "failed") return `failed: ${String(i.error?.message ?? "")}`;
  if (!i.verdict) return "";
  if (i.effect) return `${i.verdict}: ${i.effect}`;
  if (i.ambiguous_between?.length) return `${i.verdict}: ${i.ambiguous_between.join(", ")}`;
  return `${i.verdict} (${reasonText(i.reason ?? "")})`;
}

export function DiscrepancyTab({ study }: { study: StudyOut }) {
  const qc = useQueryClient();
  const list = useQuery({
    queryKey: ["discrepancies", study.id],
    queryFn: async () =>
      unwrap(await api.GET("/studies/{study_id}/discrepancies", { params: { path: { study_id: study.id }, query: { limit: 200 } } })),
    refetchInterval: (q) => (q.state.data?.items.some((i) => ACTIVE.includes(i.state)) ? 1000 : false),
  });
  const items = list.data?.items;
  const [chosen, setChosen] = useState<number | null>(null);
  const shownId = chosen ?? items?.[0]?.id ?? null;
  const latest = useQuery<DiscrepancyOut>({
    queryKey: ["discrepancy", study.id, shownId],
    enabled: shownId !== null,
    queryFn: async () =>
      unwrap(await api.GET("/studies/{study_id}/discrepancies/{discrepancy_id}", { params: { path: { study_id: study.id, discrepancy_id: shownId! } } })),
    // followed while it goes on (the list polls itself while any is)
    refetchInterval: (q) => (q.state.data && ACTIVE.includes(q.state.data.state) ? 1000 : false),
  });
  // the one followed ended (or moved on) before the list's next poll: the list catches up at
  // once, so the list and the investigation shown never disagree for long
  const shownState = latest.data?.state;
  const listedState = items?.find((i) => i.id === shownId)?.state;
  useEffect(() => {
    if (shownState && listedState && shownState !== listedState) void qc.invalidateQueries({ queryKey: ["discrepancies", study.id] });
  }, [shownState, listedState, qc, study.id]);
  const sets = useQuery({
    queryKey: ["measurements", study.id],
    queryFn: async () => unwrap(await api.GET("/studies/{study_id}/measurements", { params: { path: { study_id: study.id } } })),
  });
  const [measurement, setMeasurement] = useState("");
  const [seeds, setSeeds] = useState("2");
  const [holdout, setHoldout] = useState("");
  const [effects, setEffects] = useState("");
  const [calibration, setCalibration] = useState<"batched" | "brent">("batched");
  // what the API's DiscrepancyIn would refuse (api/routes/discrepancy.py), checked before it
  // is asked and shown beside the field; the API's own answer still shows when it disagrees
  const formErrors: FieldError[] = [];
  const seedsN = integer(seeds, "seeds", formErrors, 1, 64, true);
  const holdoutN = integer(holdout, "holdout", formErrors, 0, 10_000);
  const [tried, setTried] = useState(false);
  const start = useMutation({
    mutationFn: async () => {
      const body = {
        seeds: seedsN!,
        measurement_id: measurement ? Number(measurement) : null,
        holdout: holdoutN ?? null,
        effects: effects.trim() === "" ? null : effects.split(",").map((e) => e.trim()).filter(Boolean),
        calibration,
      };
      return unwrap(await api.POST("/studies/{study_id}/discrepancy", { params: { path: { study_id: study.id } }, body }));
    },
    onSuccess: (row) => {
      qc.setQueryData(["discrepancy", study.id, row.id], row);
      setChosen(row.id);
      void qc.invalidateQueries({ queryKey: ["discrepancies", study.id] });
    },
  });
  const [reportError, setReportError] = useState<unknown>(null);
  const report = (id: number) => {
    setReportError(null);
    download(`/studies/${study.id}/discrepancies/${id}/report.html`, `study-${study.id}-discrepancy-${id}.html`).catch(setReportError);
  };
  const columns: Column<Summary>[] = [
    { key: "id", label: "#", value: (i) => i.id, numeric: true },
    { key: "state", label: "State", value: (i) => i.state, render: (i) => <span className={`state ${i.state}`}>{i.state}</span> },
    { key: "created", label: "Asked", value: (i) => i.created_at, render: (i) => when(i.created_at) },
    { key: "finished", label: "Finished", value: (i) => i.finished_at ?? "", render: (i) => (i.finished_at ? when(i.finished_at) : "–") },
    { key: "outcome", label: "Verdict", value: (i) => outcomeText(i) },
    { key: "seeds", label: "Seeds", value: (i) => i.seeds ?? null, numeric: true },
    { key: "effects", label: "Candidates", value: (i) => (i.effects ? i.effects.join(", ") : "all") },
    { key: "runs", label: "Runs", value: (i) => runsText(i.runs) },
    {
      key: "actions",
      label: "Actions",
      value: () => "",
      render: (i) => (
        <span className="actions">
          <button type="button" className="small" aria-pressed={i.id === shownId} onClick={() => setChosen(i.id)}>
            Show #{i.id}
          </button>
          {i.report && (
            <button type="button" className="small" onClick={() => report(i.id)}>
              Report #{i.id} (HTML)
            </button>
          )}
        </span>
      ),
    },
  ];
  const apiErr = start.error instanceof ApiError ? start.error : null;
  // the form's own error for a field first (once a start was tried, or as soon as it is
  // typed wrong), else the API's
  const formErr = (f: string) => (tried || formErrors.some((e) => e.field === f && !e.message.startsWith("a number is required")) ? formErrors.find((e) => e.field === f) : undefined);
  const errFor = (f: string): { message: string; hint?: string | null } | null =>
    formErr(f) ?? (apiErr && apiErr.field?.split(".")[0] === f ? apiErr : null);
  const fieldError = (f: string) => {
    const e = errFor(f);
    return e ? (
      <span id={`disc-${f}-error`} className="field-error" role="alert">
        {e.message}
        {e.hint ? <span className="hint"> ({e.hint})</span> : null}
      </span>
    ) : null;
  };
  const placed = ["measurement_id", "measured", "seeds", "holdout", "effects", "calibration"].some((f) => apiErr && apiErr.field?.split(".")[0] === f);
  const row = shownId === null ? (items ? null : undefined) : latest.data;
  const busy = items?.[0] ? ACTIVE.includes(items[0].state) : false;

  return (
    <section>
      <h2>Start an investigation</h2>
      <p className="muted">
        Simulates the study's model at every measured setting, tests the disagreement, names the missing effect (if one
        explains it), calibrates it and measures the gap before and after. Its simulations are runs of this study on
        the study's own backend (listed on the Runs tab), in batches.
      </p>
      <form
        className="row"
        onSubmit={(e) => {
          e.preventDefault();
          setTried(true);
          if (formErrors.length === 0) start.mutate();
        }}
      >
        <div className={`field ${errFor("measurement_id") || errFor("measured") ? "has-error" : ""}`}>
          <label htmlFor="disc-measurement">Measured data</label>
          <select id="disc-measurement" value={measurement} onChange={(e) => setMeasurement(e.target.value)} aria-invalid={errFor("measurement_id") || errFor("measured") ? true : undefined}>
            <option value="">the latest upload</option>
            {(sets.data ?? []).map((m) => (
              <option key={m.id} value={String(m.id)}>
                #{m.id} {m.filename} ({m.n_rows} rows)
              </option>
            ))}
          </select>
          {fieldError("measurement_id")}
          {fieldError("measured")}
        </div>
        <div className={`field ${errFor("seeds") ? "has-error" : ""}`}>
          <label htmlFor="disc-seeds">Seeds per setting</label>
          <input id="disc-seeds" inputMode="numeric" value={seeds} onChange={(e) => { start.reset(); setSeeds(e.target.value); }} aria-invalid={errFor("seeds") ? true : undefined} aria-describedby={errFor("seeds") ? "disc-seeds-error" : undefined} />
          {fieldError("seeds")}
        </div>
        <div className={`field ${errFor("holdout") ? "has-error" : ""}`}>
          <label htmlFor="disc-holdout">Settings held out</label>
          <input id="disc-holdout" inputMode="numeric" placeholder="a third" value={holdout} onChange={(e) => { start.reset(); setHoldout(e.target.value); }} aria-invalid={errFor("holdout") ? true : undefined} aria-describedby={errFor("holdout") ? "disc-holdout-error" : undefined} />
          {fieldError("holdout")}
        </div>
        <div className={`field ${errFor("effects") ? "has-error" : ""}`}>
          <label htmlFor="disc-effects">Candidates (comma-separated)</label>
          <input id="disc-effects" placeholder="all the backend has" value={effects} onChange={(e) => setEffects(e.target.value)} aria-invalid={errFor("effects") ? true : undefined} />
          {fieldError("effects")}
        </div>
        <div className={`field ${errFor("calibration") ? "has-error" : ""}`}>
          <label htmlFor="disc-calibration">Strength search</label>
          <select id="disc-calibration" value={calibration} onChange={(e) => setCalibration(e.target.value === "brent" ? "brent" : "batched")} aria-invalid={errFor("calibration") ? true : undefined}>
            <option value="batched">batched (a grid, then its vertex: two batches)</option>
            <option value="brent">Brent (one batch a step)</option>
          </select>
          {fieldError("calibration")}
        </div>
        <button type="submit" disabled={start.isPending || busy}>
          Start investigation
        </button>
      </form>
      {!placed && <ErrorText error={start.error} />}
      <ErrorText error={list.error ?? latest.error ?? sets.error} />

      <h2>Investigations</h2>
      {row === null && <p className="muted">No investigation yet.</p>}
      {items && items.length > 0 && (
        <DataTable caption="Every investigation of this study, newest first" columns={columns} rows={items} rowKey={(i) => i.id} />
      )}
      <ErrorText error={reportError} />

      {row && <h2>Investigation #{row.id}{row.id === items?.[0]?.id ? " (the latest)" : ""}</h2>}
      {row && (
        <p role="status" data-testid="discrepancy-state">
          #{row.id}: <span className={`state ${row.state}`}>{row.state}</span>, started {when(row.started_at ?? row.created_at)}
          {row.finished_at ? `, finished ${when(row.finished_at)}` : ""}
          {row.runs && Object.keys(row.runs).length > 0 ? `; its runs: ${runsText(row.runs)}` : ""}
          {row.state === "waiting" && row.wait_reason ? `; waiting: ${row.wait_reason}` : ""}
        </p>
      )}
      {row?.state === "failed" && row.error && (
        <p className="error" role="alert">
          {String(row.error.message ?? JSON.stringify(row.error))}
        </p>
      )}
      {row?.state === "done" && row.result && <DiscrepancyResult doc={row.result as unknown as DiscrepancyDoc} />}
    </section>
  );
}

export function DiscrepancyResult({ doc }: { doc: DiscrepancyDoc }) {
  const detect = detectRows(doc);
  const gaps = gapRows(doc);
  const detectColumns: Column<DetectRow>[] = [
    { key: "response", label: "Response", value: (d) => d.response },
    { key: "significant", label: "Significant?", value: (d) => (d.significant ? "yes" : "no"), render: (d) => (d.significant ? <strong>✱ yes</strong> : "no") },
    { key: "p", label: "p", value: (d) => d.p, render: (d) => pValue(d.p), numeric: true },
    { key: "size", label: "Size (RMS residual)", value: (d) => d.magnitude, render: (d) => num(d.magnitude), numeric: true },
    { key: "mean", label: "Mean residual ± SE", value: (d) => d.mean_residual, render: (d) => `${num(d.mean_residual)} ± ${num(d.mean_residual_se, 2)}`, numeric: true },
    { key: "noise", label: "Noise SD", value: (d) => d.noise_sd, render: (d) => `${num(d.noise_sd)} (${d.noise_source})`, numeric: true },
    { key: "trend", label: "Trend over the factors", value: (d) => d.trend?.text ?? "too few settings" },
  ];
  const candidateColumns: Column<Candidate>[] = [
    { key: "name", label: "Candidate", value: (c) => c.name, render: (c) => (c.name === doc.effect ? <strong>{c.name}</strong> : c.name) },
    { key: "kind", label: "Kind", value: (c) => c.kind },
    { key: "parameter", label: "Parameter", value: (c) => (Array.isArray(c.parameter) ? c.parameter.join(" + ") : c.parameter ?? "") },
    { key: "dbic", label: "ΔBIC to best", value: (c) => c.delta_bic, render: (c) => num(c.delta_bic, 3), numeric: true },
    { key: "dnone", label: "ΔBIC vs no effect", value: (c) => c.delta_bic_vs_none, render: (c) => num(c.delta_bic_vs_none, 3), numeric: true },
    { key: "weight", label: "Weight", value: (c) => c.weight, render: (c) => num(c.weight, 3), numeric: true },
    { key: "strength", label: "Strength", value: (c) => (typeof c.strength === "number" ? c.strength : null), render: (c) => strengthText(c.strength, (v) => num(v)) },
    { key: "pfit", label: "p of fit", value: (c) => c.p_fit, render: (c) => pValue(c.p_fit), numeric: true },
    { key: "absorbed", label: "Absorbed by an existing parameter", value: (c) => (c.absorbed_by_existing ? "yes" : "no") },
  ];
  const gapColumns: Column<GapRow>[] = [
    { key: "response", label: "Response", value: (g) => g.response },
    { key: "before", label: "RMSE before ± SE", value: (g) => g.before.rmse, render: (g) => `${num(g.before.rmse)} ± ${num(g.before.rmse_se, 2)}`, numeric: true },
    { key: "after", label: "RMSE after ± SE", value: (g) => g.after?.rmse ?? null, render: (g) => (g.after ? `${num(g.after.rmse)} ± ${num(g.after.rmse_se, 2)}` : "–"), numeric: true },
    { key: "ratio", label: "After / before", value: (g) => g.ratio, render: (g) => num(g.ratio, 3), numeric: true },
    { key: "floor", label: "Noise floor", value: (g) => g.before.noise_floor, render: (g) => num(g.before.noise_floor), numeric: true },
  ];
  const verdictWords = { named: "Named", ambiguous: "Ambiguous", none: "None" }[doc.verdict] ?? doc.verdict;
  return (
    <>
      <h3>1. Detect</h3>
      <p>
        {doc.significant ? "The simulation disagrees with the measurements" : "No significant disagreement"} (a response is
        significant when p &lt; {num(detect[0]?.threshold ?? 0.05, 3)}, 5 % over {detect.length} responses).
      </p>
      <DataTable caption="Disagreement per response" columns={detectColumns} rows={detect} rowKey={(d) => d.response} />

      <h3>2. Verdict</h3>
      <div className="card verdict" data-testid="verdict">
        <strong>Verdict: {verdictWords}</strong>
        {doc.effect ? <> — the missing effect is <strong>{doc.effect}</strong></> : null}
        <div className="muted">{reasonText(doc.reason)}</div>
        {Object.keys(doc.calibrated).length > 0 && (
          <div>
            Calibrated: {Object.entries(doc.calibrated).map(([k, v]) => `${k} = ${num(v)}`).join(", ")}
            {doc.heldout_p !== undefined ? ` (held-out misfit p ${pValue(doc.heldout_p)})` : ""}
          </div>
        )}
      </div>
      {doc.verdict === "ambiguous" && doc.ambiguous_between && <p>Tied: {doc.ambiguous_between.join(", ")}.</p>}
      {doc.discriminating_experiment && (
        <p>
          To tell {doc.discriminating_experiment.between.join(" from ")} apart, measure at{" "}
          {Object.entries(doc.discriminating_experiment.settings).map(([k, v]) => `${k} = ${num(v)}`).join(", ")} (they differ there by{" "}
          {num(doc.discriminating_experiment.separation_sd, 3)} noise SDs).
        </p>
      )}
      {doc.unexplained && (
        <p>
          Best candidate {doc.unexplained.best_candidate} still leaves χ² {num(doc.unexplained.chi2_after_best)} (p{" "}
          {pValue(doc.unexplained.p_fit)}).
        </p>
      )}
      {doc.candidates.length > 0 ? (
        <DataTable caption="Candidates, best first" columns={candidateColumns} rows={doc.candidates} rowKey={(c) => c.name} />
      ) : (
        <p className="muted">No candidates (nothing disagrees).</p>
      )}

      <h3>3. The gap before and after</h3>
      <p className="muted">
        On the {doc.gap_on === "heldout" ? `${doc.heldout.length} held-out settings` : `${doc.training.length} training settings (none held out)`};{" "}
        {doc.simulations} simulations, {doc.seeds} seeds per setting.
      </p>
      {doc.gap_standardised && <p data-testid="shrink">{shrinkText(doc.gap_standardised)}</p>}
      <DataTable caption="Gap before and after" columns={gapColumns} rows={gaps} rowKey={(g) => g.response} />
      <Plot
        label="Gap before and after: RMSE per response with its SE, and the noise floor"
        data={[
          { type: "bar", name: "before", x: gaps.map((g) => g.response), y: gaps.map((g) => g.before.rmse), error_y: { type: "data", array: gaps.map((g) => g.before.rmse_se) } },
          ...(doc.gap_after
            ? [{ type: "bar", name: "after", x: gaps.map((g) => g.response), y: gaps.map((g) => g.after?.rmse ?? null), error_y: { type: "data", array: gaps.map((g) => g.after?.rmse_se ?? 0) } }]
            : []),
          { type: "scatter", mode: "markers", name: "noise floor", x: gaps.map((g) => g.response), y: gaps.map((g) => g.before.noise_floor), marker: { symbol: "line-ew-open", size: 30 } },
        ]}
        layout={{ barmode: "group", title: { text: "Gap before / after (RMSE)" }, yaxis: { title: { text: "RMSE (response unit)" }, rangemode: "tozero" } }}
      />
    </>
  );
}
