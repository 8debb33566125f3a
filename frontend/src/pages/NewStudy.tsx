// A new study: factors, design, responses, model order, backend and fidelity. The run sheet
// is previewed live by the API (POST /studies/preview); the API's {field, message, hint}
// is shown beside the input it names. Submit, or start it on a schedule instead.
import { useMutation, useQuery } from "@tanstack/react-query";
import { type ReactNode, useEffect, useMemo, useState } from "react";
import { ApiError, type CronPreviewOut, type PreviewOut, api, unwrap } from "../api/client";
import { createStudy, retryDelay, retryUnanswered, useSubmission } from "../api/studies";
import { Firings } from "../components/Firings";
import { ScheduleEstimate } from "../components/ScheduleEstimate";
import { type Column, DataTable } from "../components/DataTable";
import { DesignQuality } from "../components/DesignQuality";
import { ErrorText } from "../components/ErrorText";
import { num } from "../format";
import {
  ALPHAS, DESIGNS, type Doc, FIDELITIES, type FieldError, type FormState, GOALS, ORDERS, PLACEMENTS,
  blankFactor, blankForm, blankResponse, fromDocument, placeError, toDocument,
} from "../model/studyForm";
import { navigate } from "../router";

function useDebounced<T>(value: T, ms: number): T {
  const [v, setV] = useState(value);
  useEffect(() => {
    const t = setTimeout(() => setV(value), ms);
    return () => clearTimeout(t);
  }, [value, ms]);
  return v;
}

const inputId = (path: string) => `f-${path.replace(/\./g, "-")}`;

export function NewStudy({ from }: { from?: number }) {
  const [form, setForm] = useState<FormState>(blankForm);
  const [loadedFrom, setLoadedFrom] = useState<number | undefined>(undefined);
  const [serverError, setServerError] = useState<FieldError | null>(null);
  const [showErrors, setShowErrors] = useState(false);
  const [schedule, setSchedule] = useState({ on: false, name: "", cron: "0 1 * * *", timezone: "UTC" });

  const source = useQuery({
    queryKey: ["study", from],
    enabled: from !== undefined,
    queryFn: async () => unwrap(await api.GET("/studies/{study_id}", { params: { path: { study_id: from! } } })),
  });
  useEffect(() => {
    if (source.data && loadedFrom !== source.data.id) {
      const f = fromDocument(source.data.document as Doc);
      f.name = `${f.name} (copy)`;
      setForm(f);
      setLoadedFrom(source.data.id);
    }
  }, [source.data, loadedFrom]);

  const { doc, errors } = useMemo(() => toDocument(form), [form]);
  const docJson = useDebounced(JSON.stringify(doc), 400);
  const preview = useQuery<PreviewOut, ApiError>({
    queryKey: ["preview", docJson],
    enabled: errors.length === 0,
    retry: false,
    queryFn: async () => unwrap(await api.POST("/studies/preview", { body: JSON.parse(docJson) })),
  });

  // the schedule's cron as typed, checked and expanded by the API (never parsed here)
  // with the template (once the form is complete): its estimate at the cron's rate, and the
  // weekly cap checked as creating the schedule checks it
  const cronKey = useDebounced(JSON.stringify([schedule.cron, schedule.timezone]), 400);
  const template = errors.length === 0 ? docJson : null;
  const firings = useQuery<CronPreviewOut, ApiError>({
    queryKey: ["cron-preview", cronKey, template],
    enabled: schedule.on,
    retry: false,
    queryFn: async () => {
      const [cron, timezone] = JSON.parse(cronKey) as [string, string];
      const body = { cron, timezone, count: 5, template: template ? (JSON.parse(template) as Record<string, unknown>) : null };
      return unwrap(await api.POST("/schedules/preview", { body }));
    },
  });

  const submission = useSubmission();
  const submit = useMutation({
    mutationFn: async () => {
      if (schedule.on) {
        const s = unwrap(await api.POST("/schedules", { body: { name: schedule.name || form.name, cron: schedule.cron, timezone: schedule.timezone, template: doc, enabled: true } }));
        return { schedule: s.id, study: null as number | null };
      }
      const s = await createStudy(doc, submission);
      return { schedule: null as number | null, study: s.id };
    },
    // a study is created under the submission's Idempotency-Key, so sending it again when
    // no answer came cannot make a second one (a schedule has no key: not retried)
    retry: (n, err) => !schedule.on && retryUnanswered(n, err),
    retryDelay,
    onSuccess: (r) => (r.study ? navigate({ page: "study", id: r.study, tab: "runs" }) : navigate({ page: "schedules" })),
    onError: (e) => {
      if (e instanceof ApiError) setServerError({ field: e.field ?? "", message: e.message, hint: e.hint });
    },
  });

  // The error to show: the form's own first, else the API's (from the preview or submit).
  const apiError: FieldError | null =
    serverError ?? (preview.error instanceof ApiError ? { field: preview.error.field ?? "", message: preview.error.message, hint: preview.error.hint } : null);
  const shown = [
    "name", "factors", "design", "design.type", "design.center_points", "design.placement", "design.alpha", "design.levels",
    "design.seed", "responses", "model.order", "simulation", "simulation.fidelity", "schedule.cron", "schedule.timezone", "cron", "timezone",
    ...form.factors.flatMap((_, i) => [`factors.${i}`, ...["name", "unit", "low", "high"].map((k) => `factors.${i}.${k}`)]),
    ...form.responses.flatMap((_, i) => [`responses.${i}`, ...["name", "unit", "goal", "lower", "upper", "target", "weight", "importance", "metric"].map((k) => `responses.${i}.${k}`)]),
  ];
  const cronError: FieldError | null =
    schedule.on && firings.error instanceof ApiError ? { field: firings.error.field ?? "cron", message: firings.error.message, hint: firings.error.hint } : null;
  const all: FieldError[] = [
    ...(showErrors ? errors : errors.filter((e) => touchedOk(e))),
    ...(apiError ? [apiError] : []),
    ...(cronError && cronError.field !== apiError?.field ? [cronError] : []),
  ];
  function touchedOk(e: FieldError) {
    return !e.message.startsWith("a number is required");
  }
  const byPlace = new Map<string, FieldError[]>();
  const unplaced: FieldError[] = [];
  for (const e of all) {
    const place = placeError(e.field, shown);
    if (place) byPlace.set(place, [...(byPlace.get(place) ?? []), e]);
    else unplaced.push(e);
  }
  const errAt = (path: string) => byPlace.get(path) ?? [];
  const errId = (path: string) => `${inputId(path)}-error`;

  function fieldMsg(path: string) {
    const es = errAt(path);
    if (!es.length) return null;
    return (
      <span id={errId(path)} className="field-error" role="alert">
        {es.map((e, i) => (
          <span key={i}>
            {e.message}
            {e.hint ? <span className="hint"> ({e.hint})</span> : null}
          </span>
        ))}
      </span>
    );
  }

  function edit(mut: (f: FormState) => void) {
    setServerError(null);
    setForm((f) => {
      const copy: FormState = structuredClone(f);
      mut(copy);
      return copy;
    });
  }

  function field(props: { path: string; label: string; children: (a: { id: string; describedBy?: string; invalid?: boolean }) => ReactNode; className?: string }) {
    const has = errAt(props.path).length > 0;
    return (
      <div className={`field ${props.className ?? ""} ${has ? "has-error" : ""}`}>
        <label htmlFor={inputId(props.path)}>{props.label}</label>
        {props.children({ id: inputId(props.path), describedBy: has ? errId(props.path) : undefined, invalid: has || undefined })}
        {fieldMsg(props.path)}
      </div>
    );
  }

  const text = (path: string, label: string, value: string, set: (f: FormState, v: string) => void, opts: { inputMode?: "decimal" | "numeric"; className?: string; placeholder?: string } = {}) =>
    field({ path: path, label: label, className: opts.className, children: (a) => (
        <input
          id={a.id}
          aria-describedby={a.describedBy}
          aria-invalid={a.invalid}
          inputMode={opts.inputMode}
          placeholder={opts.placeholder}
          value={value}
          onChange={(e) => {
            const v = e.target.value;
            edit((f) => set(f, v));
          }}
        />
      ) });

  const select = (path: string, label: string, value: string, options: (string | string[])[], set: (f: FormState, v: string) => void) =>
    field({ path: path, label: label, children: (a) => (
        <select id={a.id} aria-describedby={a.describedBy} aria-invalid={a.invalid} value={value} onChange={(e) => { const v = e.target.value; edit((f) => set(f, v)); }}>
          {options.map((o) => {
            const [v, l] = Array.isArray(o) ? o : [o, o];
            return <option key={v} value={v}>{l}</option>;
          })}
        </select>
      ) });

  const previewColumns: Column<Doc>[] = (preview.data?.columns ?? []).map((c) => ({
    key: c, label: c, value: (r: Doc) => r[c] as string | number, numeric: true,
  }));
  const d = form.design;

  return (
    <section>
      <h1>New study</h1>
      {from !== undefined && <p className="muted">Starting from study {from}: change what you need.</p>}
      <form
        noValidate
        onSubmit={(e) => {
          e.preventDefault();
          setShowErrors(true);
          setServerError(null);
          if (errors.length === 0) submit.mutate();
        }}
      >
        <fieldset>
          <legend>Study</legend>
          <div className="row">
            {text("name", "Name", form.name, (f, v) => (f.name = v), { className: "wide" })}
            {text("description", "Description", form.description, (f, v) => (f.description = v), { className: "wide" })}
          </div>
        </fieldset>

        <fieldset>
          <legend>Factors</legend>
          {fieldMsg("factors")}
          {form.factors.map((x, i) => (
            <div className="row" key={i} role="group" aria-label={`Factor ${i + 1}`}>
              {text(`factors.${i}.name`, `Factor ${i + 1} name`, x.name, (f, v) => (f.factors[i].name = v))}
              {text(`factors.${i}.unit`, "Unit", x.unit, (f, v) => (f.factors[i].unit = v))}
              {text(`factors.${i}.low`, "Low", x.low, (f, v) => (f.factors[i].low = v), { inputMode: "decimal" })}
              {text(`factors.${i}.high`, "High", x.high, (f, v) => (f.factors[i].high = v), { inputMode: "decimal" })}
              <button type="button" className="small" aria-label={`Remove factor ${i + 1}`} onClick={() => edit((f) => f.factors.splice(i, 1))}>
                Remove
              </button>
              {fieldMsg(`factors.${i}`)}
            </div>
          ))}
          <button type="button" className="small" onClick={() => edit((f) => f.factors.push(blankFactor(f.factors.length)))}>
            Add factor
          </button>
        </fieldset>

        <fieldset>
          <legend>Design</legend>
          <div className="row">
            {select("design.type", "Design", d.type, DESIGNS, (f, v) => (f.design.type = v))}
            {d.type === "central_composite" && select("design.placement", "Axial points", d.placement, PLACEMENTS, (f, v) => (f.design.placement = v))}
            {d.type === "central_composite" && d.placement !== "face_centred" && (
              field({ path: "design.alpha", label: "Alpha (rule or value)", children: (a) => (
                  <>
                    <input id={a.id} list="alpha-rules" aria-describedby={a.describedBy} aria-invalid={a.invalid} value={d.alpha} onChange={(e) => { const v = e.target.value; edit((f) => (f.design.alpha = v)); }} />
                    <datalist id="alpha-rules">
                      {ALPHAS.map((r) => <option key={r} value={r} />)}
                    </datalist>
                  </>
                ) })
            )}
            {d.type === "full_factorial" && select("design.levels", "Levels", d.levels, ["2", "3"], (f, v) => (f.design.levels = v))}
            {text("design.center_points", "Centre points", d.center_points, (f, v) => (f.design.center_points = v), { inputMode: "numeric", placeholder: "design's default" })}
            {text("design.seed", "Randomisation seed", d.seed, (f, v) => (f.design.seed = v), { inputMode: "numeric" })}
            <div className="field">
              <label>
                <input type="checkbox" checked={d.randomize} onChange={(e) => { const v = e.target.checked; edit((f) => (f.design.randomize = v)); }} /> Randomise run order
              </label>
            </div>
          </div>
        </fieldset>

        <fieldset>
          <legend>Responses</legend>
          {fieldMsg("responses")}
          {form.responses.map((r, i) => (
            <div className="row" key={i} role="group" aria-label={`Response ${i + 1}`}>
              {text(`responses.${i}.name`, `Response ${i + 1} name`, r.name, (f, v) => (f.responses[i].name = v))}
              {text(`responses.${i}.unit`, "Unit", r.unit, (f, v) => (f.responses[i].unit = v))}
              {select(`responses.${i}.goal`, "Goal", r.goal, GOALS, (f, v) => (f.responses[i].goal = v))}
              {text(`responses.${i}.lower`, "Lower", r.lower, (f, v) => (f.responses[i].lower = v), { inputMode: "decimal" })}
              {text(`responses.${i}.upper`, "Upper", r.upper, (f, v) => (f.responses[i].upper = v), { inputMode: "decimal" })}
              {r.goal === "target" && text(`responses.${i}.target`, "Target", r.target, (f, v) => (f.responses[i].target = v), { inputMode: "decimal" })}
              {text(`responses.${i}.weight`, "Weight", r.weight, (f, v) => (f.responses[i].weight = v), { inputMode: "decimal" })}
              {select(`responses.${i}.importance`, "Importance", r.importance, ["1", "2", "3", "4", "5"], (f, v) => (f.responses[i].importance = v))}
              {form.backend === "liggghts" && text(`responses.${i}.metric`, "Simulation output", r.metric, (f, v) => (f.responses[i].metric = v), { placeholder: "e.g. chopping_rate_pct" })}
              <button type="button" className="small" aria-label={`Remove response ${i + 1}`} onClick={() => edit((f) => f.responses.splice(i, 1))}>
                Remove
              </button>
              {fieldMsg(`responses.${i}`)}
            </div>
          ))}
          <button type="button" className="small" onClick={() => edit((f) => f.responses.push(blankResponse(f.responses.length)))}>
            Add response
          </button>
        </fieldset>

        <fieldset>
          <legend>Model and simulation</legend>
          <div className="row">
            {select("model.order", "Model order", form.order, ORDERS, (f, v) => (f.order = v))}
            {select("simulation.backend", "Backend", form.backend, [["liggghts", "LIGGGHTS (DEM)"], ["surrogate", "Surrogate (fitted surfaces)"]], (f, v) => (f.backend = v))}
            {form.backend === "liggghts" && select("simulation.fidelity", "Fidelity", form.fidelity, FIDELITIES, (f, v) => (f.fidelity = v))}
          </div>
          {form.backend === "surrogate" && (
            field({ path: "simulation", label: "Surrogate models (JSON: models, noise_sd, seed, cost_s)", children: (a) => (
                <textarea id={a.id} aria-describedby={a.describedBy} aria-invalid={a.invalid} rows={8} spellCheck={false} value={form.surrogate} onChange={(e) => { const v = e.target.value; edit((f) => (f.surrogate = v)); }} />
              ) })
          )}
          {form.backend !== "surrogate" && fieldMsg("simulation")}
        </fieldset>

        <fieldset>
          <legend>When</legend>
          <div className="field">
            <label>
              <input type="checkbox" checked={schedule.on} onChange={(e) => setSchedule({ ...schedule, on: e.target.checked })} /> Start on a schedule instead of now
            </label>
          </div>
          {schedule.on && (
            <div className="row">
              <div className="field">
                <label htmlFor="f-schedule-name">Schedule name</label>
                <input id="f-schedule-name" value={schedule.name} placeholder={form.name} onChange={(e) => setSchedule({ ...schedule, name: e.target.value })} />
              </div>
              <div className={`field ${errAt("cron").length ? "has-error" : ""}`}>
                <label htmlFor="f-schedule-cron">Cron (five fields)</label>
                <input id="f-schedule-cron" value={schedule.cron} aria-describedby={errAt("cron").length ? errId("cron") : undefined} aria-invalid={errAt("cron").length > 0 || undefined} onChange={(e) => { setServerError(null); setSchedule({ ...schedule, cron: e.target.value }); }} />
                {fieldMsg("cron")}
              </div>
              <div className={`field ${errAt("timezone").length ? "has-error" : ""}`}>
                <label htmlFor="f-schedule-tz">Time zone</label>
                <input id="f-schedule-tz" value={schedule.timezone} aria-describedby={errAt("timezone").length ? errId("timezone") : undefined} aria-invalid={errAt("timezone").length > 0 || undefined} onChange={(e) => { setServerError(null); setSchedule({ ...schedule, timezone: e.target.value }); }} />
                {fieldMsg("timezone")}
              </div>
            </div>
          )}
          {schedule.on && firings.data && !cronError && (
            <div className="field" aria-live="polite">
              <span id="firings-h">Next {firings.data.next_firings.length} firings</span>
              <Firings times={firings.data.next_firings} timeZone={firings.data.timezone} label="Next firings of the cron as typed" />
              <p data-testid="schedule-estimate">
                Estimated cost: {template ? <ScheduleEstimate estimate={firings.data.estimate} /> : <span className="muted">complete the form to see it</span>}
              </p>
            </div>
          )}
        </fieldset>

        {unplaced.map((e, i) => (
          <p key={i} className="error" role="alert">
            {e.field ? <strong>{e.field}: </strong> : null}
            {e.message}
            {e.hint ? <span className="hint"> ({e.hint})</span> : null}
          </p>
        ))}
        {submit.error && !(submit.error instanceof ApiError) && <ErrorText error={submit.error} />}
        <button type="submit" disabled={submit.isPending}>
          {schedule.on ? "Create schedule" : "Start study"}
        </button>
      </form>

      <section aria-labelledby="preview-h" className="preview">
        <h2 id="preview-h">Run sheet preview</h2>
        {errors.length > 0 && <p className="muted">Complete the form to see the run sheet.</p>}
        {preview.isFetching && <p className="muted">Asking the API…</p>}
        {preview.data && errors.length === 0 && (
          <>
            <p role="status">
              <strong>{preview.data.n_runs} runs</strong>
              {preview.data.estimated_run_s != null ? `, about ${num(preview.data.estimated_run_s * preview.data.n_runs, 3)} s of simulation in all` : ""}
              {/* the cost model's core-hours (runs on their MPI ranks): what a schedule spends per firing */}
              {preview.data.estimated_core_hours != null ? `, ${num(preview.data.estimated_core_hours, 3)} core-hours` : ""}
            </p>
            {preview.data.notes.length > 0 && (
              <ul className="notes" aria-label="Design notes">
                {preview.data.notes.map((n, i) => <li key={i}>{n}</li>)}
              </ul>
            )}
            <DesignQuality quality={preview.data.quality} />
            <DataTable caption="Run sheet preview" columns={previewColumns} rows={preview.data.rows as Doc[]} rowKey={(r) => String(r[preview.data!.columns[0]])} />
          </>
        )}
      </section>
    </section>
  );
}
