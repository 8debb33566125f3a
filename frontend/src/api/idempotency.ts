// One Idempotency-Key per user submission (POST /studies, POST /studies/{id}/clone): the API
// answers a request that repeats a key with the study the first one made (docs/service.md),
// so a double click, or a retry after the answer was lost, never makes a second study.
import { ApiError } from "./client";

export const IDEMPOTENCY_HEADER = "Idempotency-Key";

/** A random UUID (v4). crypto.randomUUID exists only in secure contexts, and the dashboard
 * may be served over plain http from another host; getRandomValues exists everywhere. */
export function randomKey(): string {
  const b = crypto.getRandomValues(new Uint8Array(16));
  b[6] = (b[6] & 0x0f) | 0x40;
  b[8] = (b[8] & 0x3f) | 0x80;
  const h = Array.from(b, (x) => x.toString(16).padStart(2, "0")).join("");
  return `${h.slice(0, 8)}-${h.slice(8, 12)}-${h.slice(12, 16)}-${h.slice(16, 20)}-${h.slice(20)}`;
}

/** JSON with sorted keys: two serialisations of one request compare equal. */
export function canonical(value: unknown): string {
  return JSON.stringify(value, (_k, v: unknown) =>
    v && typeof v === "object" && !Array.isArray(v)
      ? Object.fromEntries(Object.entries(v as Record<string, unknown>).sort(([a], [b]) => (a < b ? -1 : a > b ? 1 : 0)))
      : v,
  );
}

/**
 * The key of the submission in flight. The same request (path and body) gets the same key
 * until the API has answered it for good: with a study (2xx) or a refusal (4xx, which
 * stores nothing, nor the key). No answer at all (a lost connection) or a 5xx (the API may
 * have committed before it failed) keeps the key, so sending the request again is the same
 * submission. Another request is another submission, with a new key.
 */
export class Submission {
  private current: { request: string; key: string } | null = null;

  constructor(private readonly newKey: () => string = randomKey) {}

  keyFor(path: string, body: unknown): string {
    const request = canonical({ path, body });
    if (this.current?.request !== request) this.current = { request, key: this.newKey() };
    return this.current.key;
  }

  /** Records how the request with `key` ended: a study (null) or the error it raised. */
  settled(key: string, error: unknown = null): void {
    if (this.current?.key !== key) return;
    const answered = error === null || (error instanceof ApiError && error.status < 500);
    if (answered) this.current = null;
  }

  /** Sends `send(key)` under this submission's key for the request, and settles it. */
  async send<T>(path: string, body: unknown, send: (key: string) => Promise<T>): Promise<T> {
    const key = this.keyFor(path, body);
    try {
      const out = await send(key);
      this.settled(key);
      return out;
    } catch (e) {
      this.settled(key, e);
      throw e;
    }
  }
}
