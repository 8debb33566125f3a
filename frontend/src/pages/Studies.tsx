// All studies: state, progress, ETA, runs done/failed, created, schedule; filter and sort;
// cancel, clone, delete (asked twice).
import { useMemo, useState } from "react";
import type { StudyOut } from "../api/client";
import { useStudies, useStudyActions } from "../api/studies";
import { type Column, DataTable } from "../components/DataTable";
import { ConfirmButton } from "../components/Confirm";
import { ErrorText } from "../components/ErrorText";
import { StudyProgress, eta, failedRuns, shares } from "../components/Progress";
import { FINAL_STATES, when } from "../format";
import { href, navigate } from "../router";

const STATES = ["running", "analysing", "done", "stopped", "cancelled"];

export function Studies() {
  const [state, setState] = useState("");
  const [text, setText] = useState("");
  const studies = useStudies(state || undefined);
  const { cancel, remove, clone } = useStudyActions();
  const rows = useMemo(() => {
    const t = text.trim().toLowerCase();
    const all = studies.data ?? [];
    return t ? all.filter((s) => s.name.toLowerCase().includes(t) || String(s.id) === t) : all;
  }, [studies.data, text]);

  const columns: Column<StudyOut>[] = [
    { key: "id", label: "Id", value: (s) => s.id, numeric: true, width: "5em" },
    {
      key: "name",
      label: "Name",
      value: (s) => s.name,
      render: (s) => <a href={href({ page: "study", id: s.id, tab: "runs" })} title={s.name}>{s.name}</a>,
    },
    { key: "state", label: "State", value: (s) => s.state, render: (s) => <span className={`state ${s.state}`}>{s.state}</span>, width: "7.5em" },
    { key: "progress", label: "Progress", value: (s) => shares(s).completed / Math.max(1, s.n_runs), render: (s) => <StudyProgress study={s} />, width: "14em" },
    { key: "eta", label: "ETA", value: (s) => (s.state === "running" ? s.progress.estimated_remaining_s : null), render: eta, width: "8.5em" },
    { key: "done", label: "Runs done", value: (s) => s.progress.counts.completed ?? 0, numeric: true, render: (s) => `${s.progress.counts.completed ?? 0} / ${s.n_runs}`, width: "6.5em" },
    { key: "failed", label: "Failed", value: failedRuns, numeric: true, width: "5.5em" },
    { key: "created", label: "Created", value: (s) => s.created_at, render: (s) => when(s.created_at), width: "13em" },
    { key: "schedule", label: "Schedule", value: (s) => s.schedule_id ?? null, render: (s) => (s.schedule_id ? `#${s.schedule_id}` : "–"), width: "6.5em" },
    {
      key: "actions",
      label: "Actions",
      value: () => null,
      width: "21em",
      render: (s) => (
        <span className="actions">
          <ConfirmButton
            label="Cancel"
            question={`Cancel ${s.name}?`}
            disabled={FINAL_STATES.includes(s.state)}
            onConfirm={() => cancel.mutate(s.id)}
          />
          <button
            type="button"
            className="small"
            onClick={() => clone.mutate({ id: s.id }, { onSuccess: (n) => navigate({ page: "study", id: n.id, tab: "runs" }) })}
          >
            Clone
          </button>
          <a className="button small" href={href({ page: "new", from: s.id })}>
            Edit as new
          </a>
          <ConfirmButton label="Delete" question={`Delete ${s.name} and its runs?`} onConfirm={() => remove.mutate(s.id)} />
        </span>
      ),
    },
  ];

  return (
    <section>
      <h1>Studies</h1>
      <div className="filters">
        <label>
          Filter by name
          <input type="search" value={text} onChange={(e) => setText(e.target.value)} />
        </label>
        <label>
          State
          <select value={state} onChange={(e) => setState(e.target.value)}>
            <option value="">any</option>
            {STATES.map((s) => (
              <option key={s}>{s}</option>
            ))}
          </select>
        </label>
        <span className="muted" role="status">
          {studies.data ? `${rows.length} of ${studies.data.length} studies` : "Loading…"}
        </span>
      </div>
      <ErrorText error={studies.error ?? cancel.error ?? remove.error ?? clone.error} />
      <DataTable caption="Studies" columns={columns} rows={rows} rowKey={(s) => s.id} virtual height={600} empty="No studies yet: start one under New study." />
    </section>
  );
}
