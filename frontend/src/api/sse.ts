// Server-sent events over fetch: EventSource cannot send the X-API-Key header. The reader
// reconnects with Last-Event-ID, so no event is lost or repeated across a dropped
// connection; the API ends the stream after the study's final event, and a stream that ends
// before it is a dropped one (tests/sse.test.ts drops it both ways against the real API).
import { FINAL_STATES } from "../format";
import { getKey } from "./auth";

export interface SseEvent {
  id: string | null;
  event: string;
  data: string;
}

/** Splits an SSE byte stream's text into events; returns the events and the unread tail. */
export function parseSse(buffer: string): { events: SseEvent[]; rest: string } {
  const events: SseEvent[] = [];
  const text = buffer.replace(/\r\n?/g, "\n");
  const blocks = text.split("\n\n");
  const rest = blocks.pop() ?? "";
  for (const block of blocks) {
    let id: string | null = null;
    let event = "message";
    const data: string[] = [];
    for (const line of block.split("\n")) {
      if (line === "" || line.startsWith(":")) continue;
      const colon = line.indexOf(":");
      const name = colon < 0 ? line : line.slice(0, colon);
      let value = colon < 0 ? "" : line.slice(colon + 1);
      if (value.startsWith(" ")) value = value.slice(1);
      if (name === "id") id = value;
      else if (name === "event") event = value;
      else if (name === "data") data.push(value);
    }
    if (data.length || id !== null) events.push({ id, event, data: data.join("\n") });
  }
  return { events, rest };
}

export interface StreamHandle {
  close(): void;
}

export interface FollowOptions {
  /** wait before reconnecting after a dropped stream */
  retryMs?: number;
  /** the API's origin ("" in the page: the page's own) */
  baseUrl?: string;
  fetch?: typeof fetch;
}

/** A study event's state, when the event is a study's (its data is the API's JSON). */
function studyState(e: SseEvent): string | null {
  if (e.event !== "study") return null;
  try {
    const state = (JSON.parse(e.data) as { state?: unknown }).state;
    return typeof state === "string" ? state : null;
  } catch {
    return null;
  }
}

/** Follows a study's events until the stream ends after the study's final event, or close()
 * is called. A stream that drops (an error, or a close before the final event: a restarted
 * API, a proxy's idle timeout) is opened again with Last-Event-ID, the id of the last event
 * handed on, so the API resumes after it: no event is lost or handed on twice. */
export function followEvents(
  studyId: number,
  onEvent: (e: SseEvent) => void,
  onEnd: () => void = () => {},
  options: FollowOptions = {},
): StreamHandle {
  const { retryMs = 2000, baseUrl = "" } = options;
  const fetchImpl = options.fetch ?? ((input: RequestInfo | URL, init?: RequestInit) => fetch(input, init));
  const controller = new AbortController();
  let lastId: string | null = null;
  let final = false; // the study's final event seen: the API ends the stream after it
  let closed = false;

  /** True when following is over (the final event seen, or a refusal that will not change). */
  async function once(): Promise<boolean> {
    const headers: Record<string, string> = { Accept: "text/event-stream" };
    const key = getKey();
    if (key) headers["X-API-Key"] = key;
    if (lastId) headers["Last-Event-ID"] = lastId;
    const res = await fetchImpl(`${baseUrl}/studies/${studyId}/events`, { headers, signal: controller.signal });
    if (!res.ok || !res.body) return res.status >= 400 && res.status < 500;
    const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
    let buffer = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return final;
      buffer += value;
      const { events, rest } = parseSse(buffer);
      buffer = rest;
      for (const e of events) {
        if (e.id) lastId = e.id;
        const state = studyState(e);
        if (state !== null) final = FINAL_STATES.includes(state);
        onEvent(e);
      }
    }
  }

  (async () => {
    while (!closed) {
      try {
        if (await once()) break;
      } catch {
        if (closed) return;
      }
      await new Promise((r) => setTimeout(r, retryMs));
    }
    if (!closed) onEnd();
  })();

  return {
    close() {
      closed = true;
      controller.abort();
    },
  };
}
