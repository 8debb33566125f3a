// Measured (field) data: upload a CSV with factor and response columns; analyse again.
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useRef, useState } from "react";
import { type MeasurementOut, type StudyOut, api, authFetch, unwrap } from "../../api/client";
import { type Column, DataTable } from "../../components/DataTable";
import { ErrorText } from "../../components/ErrorText";
import { FINAL_STATES, num, when } from "../../format";

export function MeasurementsTab({ study }: { study: StudyOut }) {
  const qc = useQueryClient();
  const input = useRef<HTMLInputElement>(null);
  const [picked, setPicked] = useState<string | null>(null);
  const list = useQuery({
    queryKey: ["measurements", study.id],
    queryFn: async () => unwrap(await api.GET("/studies/{study_id}/measurements", { params: { path: { study_id: study.id } } })),
  });
  const upload = useMutation({
    mutationFn: async () => {
      const file = input.current?.files?.[0];
      if (!file) throw new Error("Choose a CSV file first.");
      const body = new FormData();
      body.append("file", file);
      const res = await authFetch(`/studies/${study.id}/measurements`, { method: "POST", body });
      return (await res.json()) as MeasurementOut;
    },
    onSuccess: () => qc.invalidateQueries({ queryKey: ["measurements", study.id] }),
  });
  const reanalyse = useMutation({
    mutationFn: async () => unwrap(await api.POST("/studies/{study_id}/analysis", { params: { path: { study_id: study.id } } })),
    onSuccess: () => {
      qc.invalidateQueries({ queryKey: ["study", study.id] });
      qc.invalidateQueries({ queryKey: ["analysis", study.id] });
    },
  });
  const responses = ((study.document.responses ?? []) as { name: string }[]).map((r) => r.name);
  const columns: Column<MeasurementOut>[] = [
    { key: "id", label: "Id", value: (m) => m.id, numeric: true },
    { key: "file", label: "File", value: (m) => m.filename },
    { key: "rows", label: "Rows", value: (m) => m.n_rows, numeric: true },
    ...responses.map((n) => ({
      key: n,
      label: `${n} mean (n)`,
      value: (m: MeasurementOut) => ((m.summary[n] as { mean?: number } | undefined)?.mean ?? null),
      render: (m: MeasurementOut) => {
        const s = m.summary[n] as { mean: number | null; n: number } | undefined;
        return s ? `${num(s.mean)} (${s.n})` : "–";
      },
      numeric: true,
    })),
    { key: "at", label: "Uploaded", value: (m) => m.uploaded_at, render: (m) => when(m.uploaded_at) },
  ];
  return (
    <section>
      <h2>Upload measured data</h2>
      <p className="muted">A CSV with the study's factor columns and one column per measured response.</p>
      <form
        onSubmit={(e) => {
          e.preventDefault();
          upload.mutate();
        }}
        className="row"
      >
        <div className="field">
          <label htmlFor="measured-file">CSV file</label>
          <input id="measured-file" ref={input} type="file" accept=".csv,text/csv" onChange={(e) => setPicked(e.target.files?.[0]?.name ?? null)} />
        </div>
        <button type="submit" disabled={!picked || upload.isPending}>
          Upload
        </button>
        <button type="button" disabled={!FINAL_STATES.includes(study.state) || reanalyse.isPending} onClick={() => reanalyse.mutate()}>
          Analyse again
        </button>
      </form>
      {upload.data && (
        <p role="status">
          Stored {upload.data.filename}: {upload.data.n_rows} rows.
        </p>
      )}
      <ErrorText error={upload.error ?? reanalyse.error ?? list.error} />
      <DataTable caption="Measured data sets" columns={columns} rows={list.data ?? []} rowKey={(m) => m.id} empty="No measured data yet." />
    </section>
  );
}
