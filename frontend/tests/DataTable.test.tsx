import { act, fireEvent, render, screen, within } from "@testing-library/react";
import { describe, expect, it, vi } from "vitest";
import { type Column, DataTable } from "../src/components/DataTable";

type R = { id: number; name: string; p: number | null };
const rows: R[] = [
  { id: 1, name: "beta", p: 0.2 },
  { id: 2, name: "alpha, the first", p: null },
  { id: 3, name: "gamma", p: 0.01 },
];
const columns: Column<R>[] = [
  { key: "name", label: "Name", value: (r) => r.name },
  { key: "p", label: "p", value: (r) => r.p, numeric: true },
];

function names() {
  return within(screen.getByRole("table")).getAllByRole("row").slice(1).map((r) => r.textContent);
}

describe("DataTable", () => {
  it("sorts by a column, both ways, blanks last", () => {
    render(<DataTable caption="T" columns={columns} rows={rows} rowKey={(r) => r.id} />);
    fireEvent.click(screen.getByRole("button", { name: "p" }));
    expect(names()).toEqual(["gamma0.01", "beta0.2", "alpha, the first–"]);
    expect(screen.getByRole("columnheader", { name: "p" })).toHaveAttribute("aria-sort", "ascending");
    fireEvent.click(screen.getByRole("button", { name: "p" }));
    expect(names()[0]).toBe("beta0.2");
  });

  it("copies the rows, as sorted, as CSV", async () => {
    const writeText = vi.fn().mockResolvedValue(undefined);
    Object.assign(navigator, { clipboard: { writeText } });
    render(<DataTable caption="T" columns={columns} rows={rows} rowKey={(r) => r.id} />);
    fireEvent.click(screen.getByRole("button", { name: "Name" }));
    fireEvent.click(screen.getByRole("button", { name: "Copy as CSV" }));
    await screen.findByText("Copied 3 rows as CSV");
    expect(writeText).toHaveBeenCalledWith('Name,p\r\n"alpha, the first",\r\nbeta,0.2\r\ngamma,0.01\r\n');
  });

  it("shows text as text, never as HTML", () => {
    const evil = [{ id: 1, name: "<img src=x onerror=alert(1)>", p: 1 }];
    const { container } = render(<DataTable caption="T" columns={columns} rows={evil} rowKey={(r) => r.id} />);
    expect(container.querySelector("img")).toBeNull();
    expect(screen.getByText("<img src=x onerror=alert(1)>")).toBeInTheDocument();
  });

  it("virtual: a scroll step renders only the rows that come into view", () => {
    const many = Array.from({ length: 1000 }, (_, i) => ({ id: i, name: `study ${i}`, p: i }));
    const rendered: number[] = [];
    const cols: Column<R>[] = [
      { key: "name", label: "Name", value: (r) => r.name, render: (r) => (rendered.push(r.id), r.name), width: "20em" },
      { key: "p", label: "p", value: (r) => r.p, numeric: true },
    ];
    // jsdom lays nothing out: the scroller is given the size a browser would give it
    vi.spyOn(HTMLElement.prototype, "clientHeight", "get").mockReturnValue(370);
    vi.spyOn(HTMLElement.prototype, "clientWidth", "get").mockReturnValue(1000);
    render(<DataTable caption="T" columns={cols} rows={many} rowKey={(r) => r.id} virtual height={370} />);
    const scroller = screen.getByRole("region", { name: "T" });
    const shown = () => within(scroller).getAllByRole("row").filter((r) => !r.hasAttribute("aria-hidden")).slice(1);
    const first = shown().length;
    expect(first).toBeLessThan(40); // 10 rows in view and the overscan, not 1000
    rendered.length = 0;
    act(() => {
      scroller.scrollTop = 37 * 3; // three rows down
      fireEvent.scroll(scroller);
    });
    expect(shown()[0]).toHaveTextContent("study 0"); // still within the overscan (4 rows)
    expect(shown().length).toBe(first + 3);
    // the rows already in the DOM were not rendered again: only the three new ones
    expect([...new Set(rendered)].sort((a, b) => a - b)).toEqual(Array.from({ length: 3 }, (_, i) => first + i));
    vi.restoreAllMocks();
  });

  it("virtual: each row is placed at its own offset, the body as tall as the whole list", () => {
    const many = Array.from({ length: 1000 }, (_, i) => ({ id: i, name: `study ${i}`, p: i }));
    vi.spyOn(HTMLElement.prototype, "clientHeight", "get").mockReturnValue(370);
    vi.spyOn(HTMLElement.prototype, "clientWidth", "get").mockReturnValue(1000);
    const cols: Column<R>[] = [{ ...columns[0], width: "20em" }, columns[1]];
    render(<DataTable caption="T" columns={cols} rows={many} rowKey={(r) => r.id} virtual height={370} />);
    const table = screen.getByRole("table");
    expect(table).toHaveAttribute("aria-rowcount", "1001"); // the header and every study
    expect(table.style.getPropertyValue("--columns")).toBe("20em minmax(0, 1fr)");
    const scroller = screen.getByRole("region", { name: "T" });
    act(() => {
      scroller.scrollTop = 37 * 500;
      fireEvent.scroll(scroller);
    });
    expect(table.querySelector("tbody")).toHaveStyle({ height: `${37 * 1000}px` });
    const body = within(scroller).getAllByRole("row").slice(1);
    expect(body.length).toBeLessThan(40);
    for (const tr of body) {
      const index = Number(tr.getAttribute("aria-rowindex")) - 2; // 1 is the header
      expect(tr).toHaveTextContent(`study ${index}`);
      expect(tr.style.transform).toBe(`translateY(${index * 37}px)`);
    }
    expect(body.map((tr) => tr.textContent)).toContain("study 500500");
    vi.restoreAllMocks();
  });
});
