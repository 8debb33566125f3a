// The Studies list against the real API (tests/api-server.ts): filtered by state (the API's
// own filter, GET /studies?state=) and by name, each study with its state and runs.
import { fireEvent, screen, within } from "@testing-library/react";
import { describe, expect, inject, it, vi } from "vitest";
import { setKey } from "../src/api/auth";
import { type StudyOut, makeClient, unwrap } from "../src/api/client";
import { Studies } from "../src/pages/Studies";
import { makeSurrogateStudy } from "./surrogateStudy";
import { wrap } from "./wrap";

vi.mock("../src/api/client", async (orig) => {
  const real = await orig<typeof import("../src/api/client")>();
  return { ...real, api: real.makeClient(inject("apiUrl")) };
});
const api = makeClient(inject("apiUrl"));


const make = (name: string): Promise<StudyOut> => makeSurrogateStudy(api, name);

describe("the studies list", () => {
  it("filters by state as the API does, and by name", async () => {
    setKey(inject("apiKey"));
    const tag = `vitest-list-${Date.now()}`;
    const kept = await make(`${tag} kept`);
    const stopped = await make(`${tag} stopped`);
    unwrap(await api.POST("/studies/{study_id}/cancel", { params: { path: { study_id: stopped.id } } }));
    // jsdom lays nothing out: the list's scroller is given the size a browser would give it
    // (the list is virtual: only the rows in view are rendered)
    vi.spyOn(HTMLElement.prototype, "clientHeight", "get").mockReturnValue(600);
    vi.spyOn(HTMLElement.prototype, "clientWidth", "get").mockReturnValue(1200);
    wrap(<Studies />);
    const table = () => screen.getByRole("table", { name: "Studies" });
    // each row's name is the link to its study (the other link is "Edit as new")
    const names = () => within(table()).queryAllByRole("link").filter((a) => a.getAttribute("href")?.endsWith("/runs")).map((a) => a.textContent);
    // other tests' studies share this API: only this test's are kept in view
    fireEvent.change(screen.getByLabelText("Filter by name"), { target: { value: tag } });
    await vi.waitFor(() => expect(names().sort()).toEqual([`${tag} kept`, `${tag} stopped`]), { timeout: 10_000 });
    expect(screen.getByText(/^2 of \d+ studies$/)).toBeInTheDocument();
    // the state filter asks the API for that state only
    fireEvent.change(screen.getByLabelText("State"), { target: { value: "cancelled" } });
    await vi.waitFor(() => expect(names()).toEqual([`${tag} stopped`]), { timeout: 10_000 });
    const row = within(table()).getAllByRole("row").find((r) => r.textContent?.includes(`${tag} stopped`))!;
    expect(row).toHaveTextContent("cancelled");
    fireEvent.change(screen.getByLabelText("State"), { target: { value: "running" } });
    await vi.waitFor(() => expect(names()).toEqual([`${tag} kept`]), { timeout: 10_000 });
    vi.restoreAllMocks();
    for (const s of [kept, stopped]) unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: s.id } } }));
  });
});
