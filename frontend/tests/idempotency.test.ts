// The dashboard's Idempotency-Key on POST /studies and POST /studies/{id}/clone, against the
// real API (tests/api-server.ts): a retry after a lost answer and a double click each make
// one study; a new submission makes a new one.
import { describe, expect, inject, it } from "vitest";
import { setKey } from "../src/api/auth";
import { makeClient, unwrap } from "../src/api/client";
import { IDEMPOTENCY_HEADER, Submission, canonical, randomKey } from "../src/api/idempotency";
import { allStudies, cloneStudy, createStudy } from "../src/api/studies";
import { toDocument } from "../src/model/studyForm";
import { surrogateForm } from "./surrogateStudy";

interface Sent {
  key: string | null;
  replayed: boolean;
  status: number;
}

/** A client over the real API that records each POST's key and answer, and loses the
 * first `lose` answers after the API has made them (what a dropped connection does). */
function lossyClient(lose: number) {
  const sent: Sent[] = [];
  const client = makeClient(inject("apiUrl"), async (input: RequestInfo | URL, init?: RequestInit) => {
    const req = new Request(input, init);
    const key = req.headers.get(IDEMPOTENCY_HEADER);
    const res = await fetch(req);
    if (req.method === "POST") sent.push({ key, replayed: res.headers.get("Idempotent-Replayed") === "true", status: res.status });
    if (lose-- > 0) throw new TypeError("Failed to fetch");
    return res;
  });
  return { client, sent };
}

function doc(name: string) {
  return toDocument(surrogateForm(name)).doc;
}

const named = async (name: string) => (await allStudies(undefined, makeClient(inject("apiUrl")))).filter((s) => s.name === name);
const unique = (what: string) => `${what} ${randomKey().slice(0, 8)}`;

describe("one Idempotency-Key per submission", () => {
  it("a retry after a lost answer gets the study the first request made", async () => {
    setKey(inject("apiKey"));
    const name = unique("lost answer");
    const { client, sent } = lossyClient(1);
    const submission = new Submission();
    const err = await createStudy(doc(name), submission, client).catch((e) => e);
    expect(err).toBeInstanceOf(TypeError); // the page saw no answer ...
    expect(await named(name)).toHaveLength(1); // ... but the API made the study
    const study = await createStudy(doc(name), submission, client);
    expect(sent.map((s) => s.status)).toEqual([201, 201]);
    expect(sent[1].key).toBe(sent[0].key);
    expect(sent[0].key).toMatch(/^[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}$/);
    expect(sent.map((s) => s.replayed)).toEqual([false, true]);
    expect((await named(name)).map((s) => s.id)).toEqual([study.id]);
  });

  it("a double click makes one study, and the next submission a new one", async () => {
    setKey(inject("apiKey"));
    const name = unique("double click");
    const { client, sent } = lossyClient(0);
    const submission = new Submission();
    const [a, b] = await Promise.all([createStudy(doc(name), submission, client), createStudy(doc(name), submission, client)]);
    expect(a.id).toBe(b.id);
    expect(sent[0].key).toBe(sent[1].key);
    expect((await named(name)).length).toBe(1);
    // answered: sending the form again is a new submission (a new key, a second study)
    const c = await createStudy(doc(name), submission, client);
    expect(c.id).not.toBe(a.id);
    expect(sent[2].key).not.toBe(sent[0].key);
    expect((await named(name)).length).toBe(2);
  });

  it("a changed form is another submission; a refusal frees the key", async () => {
    setKey(inject("apiKey"));
    const { client, sent } = lossyClient(0);
    const submission = new Submission();
    const bad = { ...doc(unique("bad")), factors: [] };
    const refused = await createStudy(bad, submission, client).catch((e) => e);
    expect(refused.status).toBe(422);
    // the same (bad) request again is a new submission: the 422 stored nothing
    await createStudy(bad, submission, client).catch((e) => e);
    expect(sent[1].key).not.toBe(sent[0].key);
    // keys follow the request, not its serialisation
    expect(submission.keyFor("/studies", { a: 1, b: 2 })).toBe(submission.keyFor("/studies", { b: 2, a: 1 }));
    expect(submission.keyFor("/studies", { a: 1 })).not.toBe(submission.keyFor("/studies", { a: 2 }));
    expect(canonical({ b: [{ d: 1, c: 2 }], a: null })).toBe('{"a":null,"b":[{"c":2,"d":1}]}');
  });

  it("a clone retried after a lost answer is one clone", async () => {
    setKey(inject("apiKey"));
    const name = unique("clone source");
    const source = unwrap(await makeClient(inject("apiUrl")).POST("/studies", { body: doc(name) as never }));
    const { client, sent } = lossyClient(1);
    const submission = new Submission();
    const cloneName = unique("the clone");
    const err = await cloneStudy({ id: source.id, name: cloneName }, submission, client).catch((e) => e);
    expect(err).toBeInstanceOf(TypeError);
    const clone = await cloneStudy({ id: source.id, name: cloneName }, submission, client);
    expect(sent[1]).toEqual({ key: sent[0].key, replayed: true, status: 201 });
    expect((await named(cloneName)).map((s) => s.id)).toEqual([clone.id]);
    // a clone of another study is another submission
    const other = await cloneStudy({ id: clone.id, name: cloneName }, submission, client);
    expect(sent[2].key).not.toBe(sent[0].key);
    expect(other.id).not.toBe(clone.id);
  });
});
