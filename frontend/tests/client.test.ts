// The typed client against the real API (started by tests/api-server.ts).
import { describe, expect, inject, it } from "vitest";
import { clearKey, setKey } from "../src/api/auth";
import { ApiError, makeClient, unwrap } from "../src/api/client";
import { type FormState, toDocument } from "../src/model/studyForm";
import { surrogateForm } from "./surrogateStudy";

const api = makeClient(inject("apiUrl"));

describe("the API client", () => {
  it("sends the tab's key and reads a page of studies", async () => {
    setKey(inject("apiKey"));
    const page = unwrap(await api.GET("/studies", { params: { query: { limit: 5 } } }));
    expect(page.limit).toBe(5);
    expect(Array.isArray(page.items)).toBe(true);
  });

  it("turns a wrong key into a 401 ApiError naming the header", async () => {
    setKey("ddk_nope");
    const err = await api.GET("/studies").then(unwrap).catch((e) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect(err.status).toBe(401);
    expect(err.field).toBe("X-API-Key");
    clearKey();
  });

  it("previews the form's document: a Box-Behnken of three factors", async () => {
    setKey(inject("apiKey"));
    const { doc, errors } = toDocument(surrogateForm("vitest study"));
    expect(errors).toEqual([]);
    const preview = unwrap(await api.POST("/studies/preview", { body: doc as never }));
    expect(preview.n_runs).toBe(15); // 12 edge points and the customary 3 centre points
    expect(preview.columns).toContain("x1");
  });

  it("previews each design the form offers as the API builds it: CCD alpha and face-centred, factorials", async () => {
    setKey(inject("apiKey"));
    const cases: [Partial<FormState["design"]>, number, number][] = [
      // [the form's design, runs, the largest |x1| (factors run -1..1: axial points beyond 1 unless face-centred)]
      [{ type: "central_composite", placement: "face_centred" }, 16, 1],
      [{ type: "central_composite", placement: "circumscribed", alpha: "rotatable" }, 16, 1.6818],
      [{ type: "central_composite", placement: "circumscribed", alpha: "1.5" }, 16, 1.5],
      [{ type: "full_factorial", levels: "2" }, 10, 1],
      [{ type: "full_factorial", levels: "3" }, 28, 1],
    ];
    for (const [design, runs, reach] of cases) {
      const f = surrogateForm("vitest study");
      Object.assign(f.design, design, { center_points: "2", seed: "1" });
      const { doc, errors } = toDocument(f);
      expect(errors).toEqual([]);
      const preview = unwrap(await api.POST("/studies/preview", { body: doc as never }));
      expect([design, preview.n_runs]).toEqual([design, runs]);
      const rows = preview.rows as Record<string, number>[];
      expect(Math.max(...rows.map((r) => Math.abs(r.x1)))).toBeCloseTo(reach, 3);
      expect(rows.filter((r) => r.A_coded === 0 && r.B_coded === 0 && r.C_coded === 0).length).toBeGreaterThanOrEqual(2);
    }
  });

  it("gets the API's {field, message} for what only the API checks", async () => {
    setKey(inject("apiKey"));
    const f = surrogateForm("vitest study");
    f.surrogate = JSON.stringify({ models: { y1: { Intercept: 1 } }, noise_sd: -1 });
    const { doc, errors } = toDocument(f);
    expect(errors).toEqual([]);
    const err = await api.POST("/studies/preview", { body: doc as never }).then(unwrap).catch((e) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect(err.status).toBe(422);
    expect(err.field).toMatch(/^simulation/);
    expect(err.message).toMatch(/noise_sd/);
  });

  it("re-optimises only a finished study, and names an unknown response", async () => {
    setKey(inject("apiKey"));
    const { doc } = toDocument(surrogateForm("vitest study"));
    const study = unwrap(await api.POST("/studies", { body: doc as never }));
    const post = (name: string) =>
      api
        .POST("/studies/{study_id}/criteria", {
          params: { path: { study_id: study.id } },
          body: { responses: [{ name, goal: "minimize", lower: null, upper: null, target: null, weight: null, importance: null }] },
        })
        .then(unwrap)
        .catch((e) => e);
    // no worker runs in this test server: the study stays running
    const busy = await post("y1");
    expect(busy).toBeInstanceOf(ApiError);
    expect([busy.status, busy.field]).toEqual([409, "state"]);
    const unknown = await post("torque");
    expect([unknown.status, unknown.field]).toEqual([422, "responses.0.name"]);
    expect(unknown.hint).toContain("y1");
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: study.id } } }));
  });
});
