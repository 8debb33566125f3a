// Confirmation against measured data on the Optimum tab: the rows as the API's document
// gives them, and the tab against the real API (tests/api-server.ts, no worker: the study has
// no analysis, and the API's refusal is what the tab shows).
import { screen } from "@testing-library/react";
import { describe, expect, inject, it, vi } from "vitest";
import { setKey } from "../src/api/auth";
import { makeClient, unwrap } from "../src/api/client";
import { Confirmation, confirmRows } from "../src/pages/study/Confirmation";
import synthetic from "./fixtures/synthetic_study.json";
import measuredCsv from "./fixtures/discrepancy_measured.csv?raw";
import { wrap } from "./wrap";

vi.mock("../src/api/client", async (orig) => {
  const real = await orig<typeof import("../src/api/client")>();
  return { ...real, api: real.makeClient(inject("apiUrl")) };
});

const api = makeClient(inject("apiUrl"));


describe("confirmation against measured data", () => {
  it("has a row per measured setting and response, and one for a setting outside the box", () => {
    const rows = confirmRows([
      { point: { a: 1 }, rows: ["1", "2"], m: 2, responses: { y: { value: 5, measured_n: 2, measured_mean: 5.1, inside: true, p_value: 0.8 }, z: { value: 2 } } },
      { point: { a: 9 }, rows: ["3"], error: { message: "9 is outside the factor range 0..2" } },
    ]);
    expect(rows.map((r) => [r.setting, r.response, r.c?.inside ?? null, r.error])).toEqual([
      [1, "y", true, null], // z was not measured there: no row
      [2, "", null, "9 is outside the factor range 0..2"],
    ]);
  });

  it("shows the API's refusal while the study has no analysis", async () => {
    setKey(inject("apiKey"));
    const study = unwrap(await api.POST("/studies", { body: { ...synthetic, name: "vitest confirmation" } as never }));
    wrap(<Confirmation study={study} />);
    expect(await screen.findByText(/No measured data yet/, {}, { timeout: 10_000 })).toBeInTheDocument();
    const up = await fetch(`${inject("apiUrl")}/studies/${study.id}/measurements`, {
      method: "POST",
      headers: { "X-API-Key": inject("apiKey"), "Content-Type": "text/csv" },
      body: measuredCsv,
    });
    expect(up.status).toBe(201);
    // a fresh tab: the uploaded set is the latest, asked about at once
    wrap(<Confirmation study={study} />);
    expect(await screen.findByText(/has no analysis yet/, {}, { timeout: 10_000 })).toBeInTheDocument();
    expect(screen.getByLabelText("Measured data set")).toHaveValue("");
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: study.id } } }));
  });
});
