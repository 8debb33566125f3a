import { describe, expect, it } from "vitest";
import { parseSse } from "../src/api/sse";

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
