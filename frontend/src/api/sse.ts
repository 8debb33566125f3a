// Server-sent events over fetch: EventSource cannot send the X-API-Key header. The reader
// reconnects with Last-Event-ID, so no event is lost or repeated across a dropped
// connection; the API ends the stream after the study's final event.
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

/** Follows a study's events until the stream ends or close() is called. */
export function followEvents(
  studyId: number,
  onEvent: (e: SseEvent) => void,
  onEnd: () => void = () => {},
  retryMs = 2000,
): StreamHandle {
  const controller = new AbortController();
  let lastId: string | null = null;
  let closed = false;

  async function once(): Promise<boolean> {
    const headers: Record<string, string> = { Accept: "text/event-stream" };
    const key = getKey();
    if (key) headers["X-API-Key"] = key;
    if (lastId) headers["Last-Event-ID"] = lastId;
    const res = await fetch(`/studies/${studyId}/events`, { headers, signal: controller.signal });
    if (!res.ok || !res.body) return res.status >= 400 && res.status < 500;
    const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
    let buffer = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return true;
      buffer += value;
      const { events, rest } = parseSse(buffer);
      buffer = rest;
      for (const e of events) {
        if (e.id) lastId = e.id;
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
