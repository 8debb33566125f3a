import { describe, expect, inject, it, vi } from "vitest";
import { setKey } from "../src/api/auth";
import { makeClient, unwrap } from "../src/api/client";
import { type SseEvent, followEvents, parseSse } from "../src/api/sse";
import { makeSurrogateStudy } from "./surrogateStudy";

describe("parseSse", () => {
  it("splits events as the API writes them and keeps an unfinished one for later", () => {
    const raw =
      'id: 4\nevent: run\ndata: {"id": 4, "state": "running"}\n\n' +
      ": keepalive\n\n" +
      'id: 5\nevent: study\ndata: {"id": 5,\ndata:  "state": "done"}\n\n' +
      "id: 6\nevent: ru";
    const { events, rest } = parseSse(raw);
    expect(events).toEqual([
      { id: "4", event: "run", data: '{"id": 4, "state": "running"}' },
      { id: "5", event: "study", data: '{"id": 5,\n "state": "done"}' },
    ]);
    expect(rest).toBe("id: 6\nevent: ru");
    const more = parseSse(rest + "n\ndata: {}\n\n");
    expect(more.events).toEqual([{ id: "6", event: "run", data: "{}" }]);
  });

  it("reads CRLF line ends", () => {
    expect(parseSse("id: 1\r\nevent: x\r\ndata: y\r\n\r\n").events).toEqual([{ id: "1", event: "x", data: "y" }]);
  });
});

// A dropped stream resumed against the real API (tests/api-server.ts): the first connection
// fails in the middle of an event (a network error), the second ends cleanly in the middle
// of one (an API restart, a proxy's idle timeout); each time the reader asks again with
// Last-Event-ID and the API resumes after it. The events handed on are the study's whole
// event log, in order, none lost, none twice, and the follow ends after the final event.
describe("followEvents against the real API", () => {
  it("resumes a dropped stream with Last-Event-ID: no event lost or repeated", async () => {
    const base = inject("apiUrl");
    setKey(inject("apiKey"));
    const api = makeClient(base);
    const study = await makeSurrogateStudy(api, `vitest-sse-${Date.now()}`);

    // each connection: the request's Last-Event-ID, and how it is cut after `keep` events
    const plans: { keep: number; how: "error" | "close" }[] = [{ keep: 2, how: "error" }, { keep: 2, how: "close" }];
    const asked: (string | null)[] = [];
    const cutFetch: typeof fetch = async (input, init) => {
      asked.push(new Headers(init?.headers).get("Last-Event-ID"));
      const res = await fetch(input, init);
      const plan = plans[asked.length - 1];
      if (!plan || !res.body) return res;
      const upstream = res.body.getReader();
      const decoder = new TextDecoder();
      const encoder = new TextEncoder();
      let text = "";
      let cut = false;
      const body = new ReadableStream<Uint8Array>({
        async pull(out) {
          if (cut) {
            // the read after the cut fails (an error now would discard what was sent)
            await new Promise((r) => setTimeout(r, 50));
            return out.error(new TypeError("network error"));
          }
          for (;;) {
            const { value, done } = await upstream.read();
            if (done) {
              if (text) out.enqueue(encoder.encode(text));
              return out.close();
            }
            text += decoder.decode(value, { stream: true });
            const ends = [...text.matchAll(/\n\n/g)].map((m) => m.index! + 2);
            if (ends.length > plan.keep) {
              // `keep` whole events and the first bytes of the next: the partial one must not count
              out.enqueue(encoder.encode(text.slice(0, ends[plan.keep - 1] + 12)));
              void upstream.cancel();
              if (plan.how === "error") cut = true;
              else out.close();
              return;
            }
            // the text is held until the cut point is known, then sent up to it
          }
        },
      });
      return new Response(body, { status: res.status, headers: res.headers });
    };

    const got: SseEvent[] = [];
    let ended = 0;
    const stream = followEvents(study.id, (e) => got.push(e), () => ended++, { baseUrl: base, fetch: cutFetch, retryMs: 50 });
    // events made while the reader follows: runs cancelled one by one, then the study
    for (let no = 1; no <= 6; no++) {
      unwrap(await api.POST("/studies/{study_id}/runs/{run_no}/cancel", { params: { path: { study_id: study.id, run_no: no } } }));
      await new Promise((r) => setTimeout(r, 150));
    }
    unwrap(await api.POST("/studies/{study_id}/cancel", { params: { path: { study_id: study.id } } }));
    await vi.waitFor(() => expect(ended).toBe(1), { timeout: 20_000 });
    stream.close();

    // the log as the API keeps it, read whole
    const res = await fetch(`${base}/studies/${study.id}/events?follow=false`, { headers: { "X-API-Key": inject("apiKey") } });
    const log = parseSse(await res.text()).events;
    expect(log.length).toBe(1 + study.n_runs + 1); // running, every run cancelled, the study cancelled
    expect(JSON.parse(log.at(-1)!.data).state).toBe("cancelled");
    expect(got.map((e) => e.id)).toEqual(log.map((e) => e.id));
    expect(got).toEqual(log);
    // three connections: the two cut ones resumed after the last whole event each had given
    expect(asked.length).toBeGreaterThanOrEqual(3);
    expect(asked[0]).toBeNull();
    expect(asked[1]).toBe(log[1].id);
    expect(asked[2]).toBe(log[3].id);
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: study.id } } }));
  });
});
