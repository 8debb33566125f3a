// One study: state and progress (live from the API's server-sent events), actions, and its
// tabs: runs, analysis, response surfaces, optimum, measured data, discrepancy.
import { useQuery, useQueryClient } from "@tanstack/react-query";
import { useEffect } from "react";
import { api, unwrap } from "../api/client";
import { followEvents } from "../api/sse";
import { useStudyActions } from "../api/studies";
import { ConfirmButton } from "../components/Confirm";
import { ErrorText } from "../components/ErrorText";
import { StudyProgress, eta, progressText } from "../components/Progress";
import { FINAL_STATES, duration, when } from "../format";
import { href, navigate } from "../router";
import { AnalysisTab } from "./study/AnalysisTab";
import { DiscrepancyTab } from "./study/DiscrepancyTab";
import { MeasurementsTab } from "./study/MeasurementsTab";
import { OptimumTab } from "./study/OptimumTab";
import { RunsTab } from "./study/RunsTab";
import { SurfacesTab } from "./study/SurfacesTab";
import { useAnalysis } from "./study/useAnalysis";

const TABS = [
  ["runs", "Runs"],
  ["analysis", "Analysis"],
  ["surfaces", "Response surfaces"],
  ["optimum", "Optimum"],
  ["measurements", "Measured data"],
  ["discrepancy", "Discrepancy"],
];

export default function StudyPage({ id, tab }: { id: number; tab: string }) {
  const qc = useQueryClient();
  const study = useQuery({
    queryKey: ["study", id],
    queryFn: async () => unwrap(await api.GET("/studies/{study_id}", { params: { path: { study_id: id } } })),
  });
  const analysis = useAnalysis(id, study.data?.state);
  const { cancel, remove, clone } = useStudyActions();
  const live = study.data ? !FINAL_STATES.includes(study.data.state) : false;

  useEffect(() => {
    if (!live) return;
    // events come in bursts (one per run state change): refresh at most every 300 ms
    let timer: ReturnType<typeof setTimeout> | null = null;
    let studyChanged = false;
    const refresh = (studyEvent: boolean) => {
      studyChanged ||= studyEvent;
      timer ??= setTimeout(() => {
        timer = null;
        qc.invalidateQueries({ queryKey: ["study", id] });
        qc.invalidateQueries({ queryKey: ["runs", id] });
        if (studyChanged) qc.invalidateQueries({ queryKey: ["analysis", id] });
        studyChanged = false;
      }, 300);
    };
    const stream = followEvents(id, (e) => refresh(e.event === "study"), () => refresh(true));
    return () => {
      stream.close();
      if (timer) clearTimeout(timer);
    };
  }, [id, live, qc]);

  if (study.error) return <ErrorText error={study.error} />;
  if (!study.data) return <p>Loading…</p>;
  const s = study.data;
  const current = TABS.some(([t]) => t === tab) ? tab : "runs";

  return (
    <section>
      <h1>
        {s.name} <span className="muted">#{s.id}</span>
      </h1>
      <div className="cards" aria-label="Study state">
        <div className="card">
          State: <span className={`state ${s.state}`} data-testid="study-state">{s.state}</span>
          {s.stop_reason ? <div className="muted">{s.stop_reason}</div> : null}
        </div>
        <div className="card">
          <StudyProgress study={s} /> <div className="muted">ETA {eta(s)}</div>
        </div>
        <div className="card">
          <span data-testid="study-runs">{progressText(s)}</span>
          <div className="muted">{live ? "live" : `${s.state === "cancelled" ? "cancelled after" : s.state === "stopped" ? "stopped after" : "took"} ${duration(s.progress.elapsed_s)}`}</div>
        </div>
        <div className="card">
          Created {when(s.created_at)}
          <div className="muted">{s.schedule_id ? `by schedule #${s.schedule_id}` : "by hand"}</div>
        </div>
        <div className="card actions">
          <ConfirmButton label="Cancel" question="Cancel this study?" disabled={!live} onConfirm={() => cancel.mutate(s.id)} />
          <button type="button" className="small" onClick={() => clone.mutate({ id: s.id }, { onSuccess: (n) => navigate({ page: "study", id: n.id, tab: "runs" }) })}>
            Clone
          </button>
          <a className="button small" href={href({ page: "new", from: s.id })}>
            Edit as new
          </a>
          <ConfirmButton label="Delete" question="Delete this study and its runs?" onConfirm={() => remove.mutate(s.id, { onSuccess: () => navigate({ page: "studies" }) })} />
        </div>
      </div>
      <ErrorText error={cancel.error ?? remove.error ?? clone.error} />
      <nav className="tabs" aria-label="Study">
        {TABS.map(([t, label]) => (
          <a key={t} href={href({ page: "study", id, tab: t })} aria-current={current === t ? "page" : undefined}>
            {label}
          </a>
        ))}
      </nav>
      {current === "runs" && <RunsTab study={s} />}
      {current === "analysis" && <AnalysisTab study={s} analysis={analysis} />}
      {current === "surfaces" && <SurfacesTab study={s} analysis={analysis} />}
      {current === "optimum" && <OptimumTab study={s} analysis={analysis} />}
      {current === "measurements" && <MeasurementsTab study={s} />}
      {current === "discrepancy" && <DiscrepancyTab study={s} />}
    </section>
  );
}
