// Schedules: a study template started on a cron expression in a time zone.
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { type ScheduleOut, api, unwrap } from "../api/client";
import { ConfirmButton } from "../components/Confirm";
import { type Column, DataTable } from "../components/DataTable";
import { ErrorText } from "../components/ErrorText";
import { Firings } from "../components/Firings";
import { when } from "../format";

export function Schedules() {
  const qc = useQueryClient();
  const list = useQuery({ queryKey: ["schedules"], queryFn: async () => unwrap(await api.GET("/schedules")) });
  const refresh = () => qc.invalidateQueries({ queryKey: ["schedules"] });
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
