// The runs table: state (and a cluster job's Slurm state), attempts, duration, result, log
// tail; retry and download.
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { type RunOut, type StudyOut, api, download, unwrap } from "../../api/client";
import { type Column, DataTable } from "../../components/DataTable";
import { ErrorText } from "../../components/ErrorText";
import { duration, num } from "../../format";

export function useRuns(id: number) {
  return useQuery({
    queryKey: ["runs", id],
    queryFn: async () => unwrap(await api.GET("/studies/{study_id}/runs", { params: { path: { study_id: id } } })),
  });
}

export function RunsTab({ study }: { study: StudyOut }) {
  const runs = useRuns(study.id);
  const qc = useQueryClient();
  const retry = useMutation({
    mutationFn: async (runNo: number) =>
      unwrap(await api.POST("/studies/{study_id}/runs/{run_no}/retry", { params: { path: { study_id: study.id, run_no: runNo } } })),
    onSuccess: () => {
      qc.invalidateQueries({ queryKey: ["runs", study.id] });
      qc.invalidateQueries({ queryKey: ["study", study.id] });
    },
  });
  const dl = useMutation({
    mutationFn: (runNo: number) => download(`/studies/${study.id}/runs/${runNo}/files.zip`, `study-${study.id}-run-${runNo}.zip`),
  });
  const factorNames = ((study.document.factors ?? []) as { name: string }[]).map((f) => f.name);
  const responseNames = ((study.document.responses ?? []) as { name: string }[]).map((r) => r.name);
  const columns: Column<RunOut>[] = [
    { key: "run", label: "Run", value: (r) => r.run_no, numeric: true },
    { key: "std", label: "Std", value: (r) => r.std_order, numeric: true },
    { key: "type", label: "Point", value: (r) => r.point_type },
    ...factorNames.map((n) => ({ key: `f-${n}`, label: n, value: (r: RunOut) => r.factors[n], numeric: true, render: (r: RunOut) => num(r.factors[n]) })),
    {
      key: "state",
      label: "State",
      value: (r) => r.state,
      render: (r) => (
        <>
          <span className={`state ${r.state}`}>{r.state}</span>
          {/* a run that is a cluster job: where the scheduler has it (queued: its reason) */}
          {r.scheduler_state && (r.state === "queued" || r.state === "running") && (
            <small className="scheduler">
              {" "}
              Slurm {r.scheduler_state}
              {r.scheduler_reason ? ` (${r.scheduler_reason})` : ""}
            </small>
          )}
        </>
      ),
    },
    { key: "attempts", label: "Attempts", value: (r) => r.attempts, numeric: true },
    { key: "duration", label: "Duration", value: (r) => r.duration_s ?? null, numeric: true, render: (r) => duration(r.duration_s) },
    ...responseNames.map((n) => ({ key: `r-${n}`, label: n, value: (r: RunOut) => r.result?.[n] ?? null, numeric: true, render: (r: RunOut) => num(r.result?.[n]) })),
    {
      key: "log",
      label: "Log tail",
      value: (r) => r.reason ?? r.log_tail ?? "",
      render: (r) =>
        r.reason || r.log_tail ? (
          <details>
            <summary>{r.reason ? r.reason.slice(0, 60) : "log"}</summary>
            <pre>{r.log_tail ?? ""}</pre>
          </details>
        ) : (
          "–"
        ),
    },
    {
      key: "actions",
      label: "Actions",
      value: () => null,
      render: (r) => (
        <span className="actions">
          {(r.state === "failed" || r.state === "abandoned") && (
            <button type="button" className="small" onClick={() => retry.mutate(r.run_no)}>
              Retry run {r.run_no}
            </button>
          )}
          {r.started_at && (
            <button type="button" className="small" onClick={() => dl.mutate(r.run_no)} aria-label={`Download run ${r.run_no}'s files`}>
              Download
            </button>
          )}
        </span>
      ),
    },
  ];
  return (
    <section>
      <ErrorText error={runs.error ?? retry.error ?? dl.error} />
      <DataTable caption="Runs" columns={columns} rows={runs.data ?? []} rowKey={(r) => r.run_no} />
    </section>
  );
}
