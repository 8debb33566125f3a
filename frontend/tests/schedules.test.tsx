// Schedules' fire times against the real API (tests/api-server.ts): the list shows the five
// the API computed, and the New study form previews the cron as typed, with the API's own
// error beside the cron field.
import { fireEvent, screen, within } from "@testing-library/react";
import { describe, expect, inject, it, vi } from "vitest";
import { setKey } from "../src/api/auth";
import { makeClient, unwrap } from "../src/api/client";
import { inZone } from "../src/components/Firings";
import { num } from "../src/format";
import { toDocument } from "../src/model/studyForm";
import { NewStudy } from "../src/pages/NewStudy";
import { Schedules } from "../src/pages/Schedules";
import { surrogateForm } from "./surrogateStudy";
import { wrap } from "./wrap";

vi.mock("../src/api/client", async (orig) => {
  const real = await orig<typeof import("../src/api/client")>();
  return { ...real, api: real.makeClient(inject("apiUrl")) };
});

const api = makeClient(inject("apiUrl"));


describe("schedules", () => {
  it("lists each schedule's next five firings as the API computed them", async () => {
    setKey(inject("apiKey"));
    const f = surrogateForm("vitest scheduled", 36);
    const { doc } = toDocument(f);
    const made = unwrap(
      await api.POST("/schedules", { body: { name: "vitest-weekly", cron: "15 6 * * 1", timezone: "America/New_York", template: doc, enabled: true } }),
    );
    const fires = made.next_firings ?? [];
    expect(fires).toHaveLength(5);
    wrap(<Schedules />);
    const list = await screen.findByRole("list", { name: "Next firings of vitest-weekly" }, { timeout: 10_000 });
    const items = within(list).getAllByRole("listitem");
    expect(items.map((li) => li.textContent)).toEqual(fires.map((t) => `${inZone(t, "America/New_York")} (America/New_York)`));
    // a week apart, Mondays at 06:15 in New York whatever the offset (DST included)
    const wall = fires.map((t) => new Intl.DateTimeFormat("en-GB", { weekday: "short", hour: "2-digit", minute: "2-digit", timeZone: "America/New_York" }).format(new Date(t)));
    expect(new Set(wall)).toEqual(new Set(["Mon 06:15"]));
    // its estimated cost, as GET /schedules/{id} gives it (the listing leaves it out)
    const est = unwrap(await api.GET("/schedules/{schedule_id}", { params: { path: { schedule_id: made.id } } })).estimate!;
    expect(est.firings_per_week).toBe(1);
    expect(est.core_hours_per_week).toBeGreaterThan(0);
    const row = list.closest("tr")!;
    const cell = await within(row).findByText(`${num(est.core_hours_per_week, 3)} core-hours a week`, {}, { timeout: 10_000 });
    expect(cell.closest("td")).toHaveTextContent(`(${num(est.core_hours_per_firing, 3)} a firing × 1;`);
  });

  it("disables, enables and deletes a schedule (asked twice), as the API then has it", async () => {
    setKey(inject("apiKey"));
    const f = surrogateForm("vitest toggled", 1);
    const made = unwrap(
      await api.POST("/schedules", { body: { name: "vitest-toggled", cron: "0 3 * * *", timezone: "UTC", template: toDocument(f).doc, enabled: true } }),
    );
    const get = async () => api.GET("/schedules/{schedule_id}", { params: { path: { schedule_id: made.id } } });
    wrap(<Schedules />);
    const rowOf = () => screen.getAllByRole("row").find((r) => r.textContent?.includes("vitest-toggled"))!;
    await screen.findByRole("list", { name: "Next firings of vitest-toggled" }, { timeout: 10_000 });
    fireEvent.click(within(rowOf()).getByRole("button", { name: "Disable" }));
    await within(rowOf()).findByRole("button", { name: "Enable" }, { timeout: 10_000 });
    expect(unwrap(await get()).enabled).toBe(false);
    // a disabled schedule fires never: no firings listed
    expect(screen.queryByRole("list", { name: "Next firings of vitest-toggled" })).toBeNull();
    fireEvent.click(within(rowOf()).getByRole("button", { name: "Enable" }));
    await screen.findByRole("list", { name: "Next firings of vitest-toggled" }, { timeout: 10_000 });
    expect(unwrap(await get()).enabled).toBe(true);
    fireEvent.click(within(rowOf()).getByRole("button", { name: "Delete" }));
    fireEvent.click(within(rowOf()).getByRole("button", { name: "Yes, delete" }));
    await vi.waitFor(() => expect(screen.queryByText("vitest-toggled")).toBeNull(), { timeout: 10_000 });
    expect((await get()).response.status).toBe(404);
  });

  it("shows the template's estimate at the cron's rate on the form", async () => {
    setKey(inject("apiKey"));
    const f = surrogateForm("vitest costly", 600);
    const { doc } = toDocument(f);
    const source = unwrap(await api.POST("/studies", { body: doc as never }));
    wrap(<NewStudy from={source.id} />);
    await screen.findByDisplayValue("vitest costly (copy)", {}, { timeout: 10_000 });
    fireEvent.click(screen.getByLabelText("Start on a schedule instead of now"));
    fireEvent.change(screen.getByLabelText("Cron (five fields)"), { target: { value: "0 */6 * * *" } });
    const preview = unwrap(await api.POST("/schedules/preview", { body: { cron: "0 */6 * * *", timezone: "UTC", count: 5, template: doc } }));
    const est = preview.estimate!;
    expect(est.firings_per_week).toBe(28);
    const shown = await screen.findByText(`${num(est.core_hours_per_week, 3)} core-hours a week`, {}, { timeout: 10_000 });
    expect(shown.closest("[data-testid=schedule-estimate]")).toHaveTextContent(`${num(est.core_hours_per_firing, 3)} a firing × 28`);
    unwrap(await api.DELETE("/studies/{study_id}", { params: { path: { study_id: source.id } } }));
  });

  it("previews the cron as typed and shows the API's error beside the cron field", async () => {
    setKey(inject("apiKey"));
    wrap(<NewStudy />);
    fireEvent.click(screen.getByLabelText("Start on a schedule instead of now"));
    const cron = screen.getByLabelText("Cron (five fields)");
    fireEvent.change(cron, { target: { value: "0 0 30 2 *" } });
    const err = await screen.findByText(/never fires/, {}, { timeout: 10_000 });
    expect(cron).toHaveAttribute("aria-invalid", "true");
    expect(cron.getAttribute("aria-describedby")).toBe(err.closest("[id]")!.id);
    fireEvent.change(cron, { target: { value: "0 12 * * *" } });
    const list = await screen.findByRole("list", { name: "Next firings of the cron as typed" }, { timeout: 10_000 });
    const times = within(list).getAllByRole("listitem").map((li) => li.querySelector("time")!.getAttribute("dateTime")!);
    expect(times).toHaveLength(5);
    const preview = unwrap(await api.POST("/schedules/preview", { body: { cron: "0 12 * * *", timezone: "UTC", count: 5 } }));
    expect(times).toEqual(preview.next_firings);
    expect(times.every((t) => new Date(t).getUTCHours() === 12)).toBe(true);
    expect(screen.queryByText(/never fires/)).toBeNull();
  });
});
