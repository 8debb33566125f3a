// Schedules: a study template started on a cron expression in a time zone, each with its
// estimated cost (core-hours a firing and a week, from GET /schedules/{id}: the listing leaves
// it out, since the DEM cost model takes a while per template).
import { useMutation, useQueries, useQuery, useQueryClient } from "@tanstack/react-query";
import { type ScheduleOut, api, unwrap } from "../api/client";
import { ConfirmButton } from "../components/Confirm";
import { type Column, DataTable } from "../components/DataTable";
import { ErrorText } from "../components/ErrorText";
import { Firings } from "../components/Firings";
import { ScheduleEstimate } from "../components/ScheduleEstimate";
import { when } from "../format";

export function Schedules() {
  const qc = useQueryClient();
  const list = useQuery({ queryKey: ["schedules"], queryFn: async () => unwrap(await api.GET("/schedules")) });
  const refresh = () => qc.invalidateQueries({ queryKey: ["schedules"] });
  // one schedule's estimate at a time, each row filled in as it comes (keyed by what it
  // depends on, so a re-timed schedule is asked again)
  const estimates = useQueries({
    queries: (list.data ?? []).map((s) => ({
      queryKey: ["schedule-estimate", s.id, s.cron, s.timezone],
      queryFn: async () => unwrap(await api.GET("/schedules/{schedule_id}", { params: { path: { schedule_id: s.id } } })).estimate ?? null,
      staleTime: 60_000,
    })),
  });
  const estimateOf = new Map((list.data ?? []).map((s, i) => [s.id, estimates[i]]));
  const toggle = useMutation({
    mutationFn: async (s: ScheduleOut) =>
      unwrap(await api.PATCH("/schedules/{schedule_id}", { params: { path: { schedule_id: s.id } }, body: { enabled: !s.enabled } })),
    onSuccess: refresh,
  });
  const remove = useMutation({
    mutationFn: async (id: number) => unwrap(await api.DELETE("/schedules/{schedule_id}", { params: { path: { schedule_id: id } } })),
    onSuccess: refresh,
  });
  const columns: Column<ScheduleOut>[] = [
    { key: "id", label: "Id", value: (s) => s.id, numeric: true },
    { key: "name", label: "Name", value: (s) => s.name },
    { key: "study", label: "Study", value: (s) => String(s.template.name ?? "") },
    { key: "cron", label: "Cron", value: (s) => s.cron, render: (s) => <code>{s.cron}</code> },
    { key: "tz", label: "Time zone", value: (s) => s.timezone },
    { key: "enabled", label: "Enabled", value: (s) => (s.enabled ? "yes" : "no") },
    {
      key: "next",
      label: "Next five firings",
      value: (s) => s.next_fire_at ?? null,
      render: (s) => (s.enabled ? <Firings times={s.next_firings ?? []} timeZone={s.timezone} label={`Next firings of ${s.name}`} /> : "–"),
    },
    {
      key: "estimate",
      label: "Estimated cost",
      value: (s) => estimateOf.get(s.id)?.data?.core_hours_per_week ?? null,
      render: (s) => {
        const q = estimateOf.get(s.id);
        if (!q || q.isPending) return <span className="muted">estimating…</span>;
        if (q.isError) return <span className="error">{(q.error as Error).message}</span>;
        return <ScheduleEstimate estimate={q.data} />;
      },
      numeric: true,
    },
    { key: "last", label: "Last fired", value: (s) => s.last_fired_at ?? null, render: (s) => when(s.last_fired_at) },
    {
      key: "actions",
      label: "Actions",
      value: () => null,
      render: (s) => (
        <span className="actions">
          <button type="button" className="small" onClick={() => toggle.mutate(s)}>
            {s.enabled ? "Disable" : "Enable"}
          </button>
          <ConfirmButton label="Delete" question={`Delete schedule ${s.name}?`} onConfirm={() => remove.mutate(s.id)} />
        </span>
      ),
    },
  ];
  return (
    <section>
      <h1>Schedules</h1>
      <p className="muted">A schedule is made from the New study form ("Start on a schedule instead of now").</p>
      <ErrorText error={list.error ?? toggle.error ?? remove.error} />
      <DataTable caption="Schedules" columns={columns} rows={list.data ?? []} rowKey={(s) => s.id} empty="No schedules." />
    </section>
  );
}
