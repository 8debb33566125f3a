// A schedule's fire times, as the API computes them (api/cron.py and store/schedules.py; the
// dashboard never reads cron itself): a list of times, each in the schedule's own zone and
// in the browser's.
import { when } from "../format";

const zoned = new Map<string, Intl.DateTimeFormat>();

/** `iso` as a wall-clock time in `timeZone` (the API accepted the zone; a zone this
 * browser does not know falls back to the browser's own time). */
export function inZone(iso: string, timeZone: string): string {
  let f = zoned.get(timeZone);
  if (!f) {
    try {
      f = new Intl.DateTimeFormat(undefined, { dateStyle: "medium", timeStyle: "short", timeZone });
    } catch {
      return when(iso);
    }
    zoned.set(timeZone, f);
  }
  return f.format(new Date(iso));
}

export function Firings({ times, timeZone, label }: { times: string[]; timeZone: string; label: string }) {
  if (times.length === 0) return <span className="muted">–</span>;
  return (
    <ol className="firings" aria-label={label}>
      {times.map((t) => (
        <li key={t}>
          <time dateTime={t}>{inZone(t, timeZone)}</time>
          {timeZone !== "UTC" && <span className="muted"> ({timeZone})</span>}
        </li>
      ))}
    </ol>
  );
}
