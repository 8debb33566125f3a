// A study's progress as the Studies list and the Study page show it. The API's
// `percent_done` is the share of runs *settled* (completed, abandoned or cancelled: what the
// ETA needs), so a cancelled study reads 88 % with none of its runs done. Here the bar is the
// share of runs completed, and the runs that will never complete (cancelled, failed for
// good) are named beside it, from the API's counts per run state.
import type { StudyOut } from "../api/client";
import { duration } from "../format";

export interface Shares {
  total: number;
  completed: number;
  /** failed for good (abandoned) and failed awaiting a retry */
  failed: number;
  cancelled: number;
  /** queued or running */
  open: number;
  /** completed / total in per cent, rounded down: 100 only when every run completed */
  donePercent: number;
}

export function shares(study: StudyOut): Shares {
  const c = study.progress.counts;
  const total = study.n_runs;
  const completed = c.completed ?? 0;
  const failed = failedRuns(study);
  const cancelled = c.cancelled ?? 0;
  const open = (c.queued ?? 0) + (c.running ?? 0);
  const donePercent = total ? Math.floor((100 * completed) / total) : 0;
  return { total, completed, failed, cancelled, open, donePercent };
}

/** "0 of 17 runs done, 2 failed, 15 cancelled" (cancelled only when some are). */
export function progressText(study: StudyOut): string {
  const s = shares(study);
  const parts = [`${s.completed} of ${s.total} runs done`, `${s.failed} failed`];
  if (s.cancelled) parts.push(`${s.cancelled} cancelled`);
  return parts.join(", ");
}

export function StudyProgress({ study }: { study: StudyOut }) {
  const s = shares(study);
  const notes = [s.failed ? `${s.failed} failed` : "", s.cancelled ? `${s.cancelled} cancelled` : ""].filter(Boolean);
  return (
    <span className="progress" title={progressText(study)}>
      <progress max={100} value={s.donePercent} aria-label={`${study.name}: ${progressText(study)}`} />
      <span>{s.donePercent}%</span>
      {notes.length > 0 && <span className="muted">{notes.join(", ")}</span>}
    </span>
  );
}

/** The time left: an estimate while runs run, else why there is none. */
export function eta(study: StudyOut): string {
  const r = study.progress.estimated_remaining_s;
  switch (study.state) {
    case "running":
      return r === null || r === undefined ? "estimating" : duration(r);
    case "analysing":
      return "analysing";
    case "done":
      return "finished";
    case "stopped":
      return "none (stopped)";
    case "cancelled":
      return "none (cancelled)";
    default:
      return "–";
  }
}

export function failedRuns(study: StudyOut): number {
  return (study.progress.counts.failed ?? 0) + (study.progress.counts.abandoned ?? 0);
}
