// A schedule's predicted cost as the API estimates it (api/estimates.py, the one estimate the
// study preview and schedules share): per firing, and at the cron's rate over the coming week.
import type { Schemas } from "../api/client";
import { duration, num } from "../format";

export type Estimate = Schemas["ScheduleEstimateOut"];

export function ScheduleEstimate({ estimate }: { estimate: Estimate | null | undefined }) {
  if (!estimate) return <span className="muted">no cost model</span>;
  return (
    <span className="estimate">
      <strong>{num(estimate.core_hours_per_week, 3)} core-hours a week</strong>
      <span className="muted">
        {" "}({num(estimate.core_hours_per_firing, 3)} a firing × {estimate.firings_per_week}; {num(estimate.core_hours_per_day, 3)} a day; a run about{" "}
        {duration(estimate.run_s)})
      </span>
    </span>
  );
}
