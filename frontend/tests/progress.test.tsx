// A study's progress as the real API reports it (tests/api-server.ts): the API's
// percent_done counts cancelled runs as settled, so a study cancelled before any run ran
// reads 100 % there. The Studies list and the Study page show the share of runs completed
// as the bar, the cancelled runs named as such, and no ETA for a cancelled study.
import { screen, within } from "@testing-library/react";
import { describe, expect, inject, it, vi } from "vitest";
import { setKey } from "../src/api/auth";
import { type StudyOut, makeClient, unwrap } from "../src/api/client";
import { listPollMs } from "../src/api/studies";
import { eta, progressText, shares } from "../src/components/Progress";
import StudyPage from "../src/pages/Study";
import { Studies } from "../src/pages/Studies";
import { makeSurrogateStudy } from "./surrogateStudy";
import { wrap } from "./wrap";

vi.mock("../src/api/client", async (orig) => {
  const real = await orig<typeof import("../src/api/client")>();
  return { ...real, api: real.makeClient(inject("apiUrl")) };
});
const api = makeClient(inject("apiUrl"));

const make = (name: string): Promise<StudyOut> => makeSurrogateStudy(api, name);

const get = async (id: number) => unwrap(await api.GET("/studies/{study_id}", { params: { path: { study_id: id } } }));

describe("a study's progress", () => {
  it("of a study cancelled before any run ran: 0 % done, its runs named cancelled, no ETA", async () => {
    setKey(inject("apiKey"));
    const tag = `vitest-progress-${Date.now()}`;
    const made = await make(`${tag} cancelled`);
    unwrap(await api.POST("/studies/{study_id}/cancel", { params: { path: { study_id: made.id } } }));
    const s = await get(made.id);
    // what the bar used to show: the API's share of runs settled (no worker ran any)
    expect(s.state).toBe("cancelled");
    expect(s.progress.counts.completed ?? 0).toBe(0);
    expect(s.progress.counts.cancelled).toBe(s.n_runs);
    expect(s.progress.percent_done).toBe(100);
    expect(shares(s)).toMatchObject({ completed: 0, cancelled: s.n_runs, donePercent: 0 });
    const words = `0 of ${s.n_runs} runs done, 0 failed, ${s.n_runs} cancelled`;
    expect(progressText(s)).toBe(words);
    expect(eta(s)).toBe("none (cancelled)");

    // the list (virtual: jsdom is given the size a browser would lay out)
    vi.spyOn(HTMLElement.prototype, "clientHeight", "get").mockReturnValue(600);
    vi.spyOn(HTMLElement.prototype, "clientWidth", "get").mockReturnValue(1200);
    const list = wrap(<Studies />);
    const row = await vi.waitFor(
      () => {
        const r = within(screen.getByRole("table", { name: "Studies" })).getAllByRole("row").find((x) => x.textContent?.includes(`${tag} cancelled`));
        if (!r) throw new Error("not listed yet");
        return r;
      },
      { timeout: 10_000 },
    );
    const bar = within(row).getByRole("progressbar", { name: `${s.name}: ${words}` });
    expect(bar).toHaveAttribute("value", "0");
    expect(row).toHaveTextContent("0%");
    expect(row).toHaveTextContent(`${s.n_runs} cancelled`);
    expect(row).not.toHaveTextContent("100%");
    expect(row).toHaveTextContent("none (cancelled)");
    list.unmount();
    vi.restoreAllMocks();

    // the study's own page
    wrap(<StudyPage id={s.id} tab="runs" />);
    const state = await screen.findByTestId("study-state", {}, { timeout: 10_000 });
    expect(state).toHaveTextContent("cancelled");
    const cards = screen.getByLabelText("Study state");
    expect(within(cards).getByRole("progressbar")).toHaveAttribute("value", "0");
    expect(screen.getByTestId("study-runs")).toHaveTextContent(words);
    expect(cards).toHaveTextContent("ETA none (cancelled)");
    expect(cards).toHaveTextContent("cancelled after");
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: s.id } } }));
  });

  it("keeps the list polling while a cancelled study still has a run open", async () => {
    setKey(inject("apiKey"));
    const made = await make(`vitest-progress-poll-${Date.now()}`);
    expect(listPollMs([await get(made.id)])).toBeGreaterThanOrEqual(3000); // running
    unwrap(await api.POST("/studies/{study_id}/cancel", { params: { path: { study_id: made.id } } }));
    const settled = await get(made.id);
    expect(listPollMs([settled])).toBe(false); // cancelled, every run settled: nothing to ask
    // the moment after a cancel, as the e2e run saw it: one run still running
    const n = settled.n_runs;
    const lagging = { ...settled, progress: { ...settled.progress, counts: { ...settled.progress.counts, cancelled: n - 1, running: 1 } } };
    expect(listPollMs([settled, lagging])).toBeGreaterThanOrEqual(3000);
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: made.id } } }));
  });

  it("of a running study: no run done yet, the ETA still being estimated", async () => {
    setKey(inject("apiKey"));
    const s = await get((await make(`vitest-progress-running-${Date.now()}`)).id);
    expect(s.state).toBe("running");
    expect(shares(s)).toMatchObject({ completed: 0, cancelled: 0, open: s.n_runs, donePercent: 0 });
    expect(progressText(s)).toBe(`0 of ${s.n_runs} runs done, 0 failed`);
    expect(eta(s)).toBe("estimating");
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: s.id } } }));
  });
});
