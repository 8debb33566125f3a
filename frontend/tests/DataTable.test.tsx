import { fireEvent, render, screen, within } from "@testing-library/react";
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
});
