// Whether the API answers: a request that fails without an answer (network down, server
// restarting) raises the banner; the next answered request lowers it. Queries retry.
import { useSyncExternalStore } from "react";

let lost = false;
const listeners = new Set<() => void>();

export function setLost(value: boolean): void {
  if (value === lost) return;
  lost = value;
  listeners.forEach((l) => l());
}

export function useConnectionLost(): boolean {
  return useSyncExternalStore(
    (l) => {
      listeners.add(l);
      return () => listeners.delete(l);
    },
    () => lost,
  );
}

/** True for a fetch that got no answer at all (TypeError from fetch). */
export function isNetworkError(err: unknown): boolean {
  return err instanceof TypeError;
}
