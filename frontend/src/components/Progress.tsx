import type { StudyOut } from "../api/client";
import { duration } from "../format";

export function StudyProgress({ study }: { study: StudyOut }) {
  const p = study.progress;
  return (
    <span className="progress">
      <progress max={100} value={p.percent_done} aria-label={`${study.name}: ${p.percent_done}% done`} />
      <span>{Math.round(p.percent_done)}%</span>
    </span>
  );
}

export function eta(study: StudyOut): string {
  const r = study.progress.estimated_remaining_s;
  if (study.state !== "running") return "–";
  return r === null || r === undefined ? "estimating" : duration(r);
}

export function failedRuns(study: StudyOut): number {
  return (study.progress.counts.failed ?? 0) + (study.progress.counts.abandoned ?? 0);
}
