// A table that sorts by any column (click or Enter on its header) and copies itself to the
// clipboard as CSV. With `virtual`, only the rows in view are in the DOM, so a list of
// thousands of studies scrolls without jank: a scroll step renders only the rows that come
// into view (each row is memoised on its data and the columns), and the table's layout is
// fixed (column widths from the columns, not from the rows in view), so the rows that change
// do not make the browser measure every cell again, nor the columns jump as they change.
// Measured by bench/frontend.py (docs/dashboard.md).
import { useVirtualizer } from "@tanstack/react-virtual";
import { type ReactNode, memo, useMemo, useRef, useState } from "react";
import { type Cell, toCsv } from "../csv";

export interface Column<T> {
  key: string;
  label: string;
  value: (row: T) => Cell;
  render?: (row: T) => ReactNode;
  numeric?: boolean;
  /** the column's width in a virtual table (CSS length); columns without one share the rest */
  width?: string;
}

interface Props<T> {
  caption: string;
  columns: Column<T>[];
  rows: T[];
  rowKey: (row: T) => string | number;
  virtual?: boolean;
  height?: number;
  rowClass?: (row: T) => string | undefined;
  empty?: string;
}

const ROW_PX = 37;

const blank = (v: Cell) => v === null || v === undefined || v === "";

/** Ascending (dir 1) or descending (-1); blank cells go last either way. */
function compare(a: Cell, b: Cell, dir: 1 | -1): number {
  if (a === b) return 0;
  if (blank(a)) return 1;
  if (blank(b)) return -1;
  if (typeof a === "number" && typeof b === "number") return dir * (a - b);
  return dir * String(a).localeCompare(String(b), undefined, { numeric: true });
}

interface RowProps<T> {
  row: T;
  columns: Column<T>[];
  className?: string;
  height?: number;
}

/** One body row; it renders again only when its row, the columns or its class change (a
 * scroll step leaves the rows still in view alone). */
const BodyRow = memo(function BodyRow<T>({ row, columns, className, height }: RowProps<T>) {
  return (
    <tr className={className} style={height ? { height } : undefined}>
      {columns.map((c) => (
        <td key={c.key} className={c.numeric ? "num" : undefined}>
          {c.render ? c.render(row) : String(c.value(row) ?? "–")}
        </td>
      ))}
    </tr>
  );
}) as <T>(props: RowProps<T>) => ReactNode;

export function DataTable<T>(props: Props<T>) {
  const { caption, columns, rows, rowKey, virtual = false, height = 520 } = props;
  const [sort, setSort] = useState<{ key: string; dir: 1 | -1 } | null>(null);
  const [copied, setCopied] = useState<string | null>(null);
  const sorted = useMemo(() => {
    if (!sort) return rows;
    const col = columns.find((c) => c.key === sort.key);
    if (!col) return rows;
    return [...rows].sort((a, b) => compare(col.value(a), col.value(b), sort.dir));
  }, [rows, columns, sort]);

  const scroller = useRef<HTMLDivElement>(null);
  // TanStack Virtual returns fresh functions each render; nothing here memoises on them
  // eslint-disable-next-line react-hooks/incompatible-library
  const virtualizer = useVirtualizer({
    count: sorted.length,
    getScrollElement: () => scroller.current,
    estimateSize: () => ROW_PX,
    overscan: 10,
    enabled: virtual,
    initialRect: { width: 1000, height },
  });
  const items = virtual ? virtualizer.getVirtualItems() : null;
  const shown = items ? items.map((i) => sorted[i.index]) : sorted;
  const padTop = items && items.length ? items[0].start : 0;
  const padBottom =
    items && items.length ? virtualizer.getTotalSize() - items[items.length - 1].end : 0;

  function toggle(key: string) {
    setSort((s) => (s && s.key === key ? { key, dir: s.dir === 1 ? -1 : 1 } : { key, dir: 1 }));
  }

  async function copy() {
    const text = toCsv(
      columns.map((c) => c.label),
      sorted.map((r) => columns.map((c) => c.value(r))),
    );
    try {
      await navigator.clipboard.writeText(text);
      setCopied(`Copied ${sorted.length} rows as CSV`);
    } catch {
      setCopied("The browser refused the clipboard");
    }
  }

  return (
    <div className="table-block">
      <div className="table-tools">
        <button type="button" className="small" onClick={copy}>
          Copy as CSV
        </button>
        <span role="status" className="muted">
          {copied}
        </span>
      </div>
      <div
        ref={scroller}
        className={virtual ? "scroller" : "table-wrap"}
        style={virtual ? { maxHeight: height } : undefined}
        tabIndex={0}
        role="region"
        aria-label={caption}
      >
        <table className={virtual ? "fixed" : undefined}>
          <caption className="visually-hidden">{caption}</caption>
          {virtual && (
            <colgroup>
              {columns.map((c) => <col key={c.key} style={c.width ? { width: c.width } : undefined} />)}
            </colgroup>
          )}
          <thead>
            <tr>
              {columns.map((c) => {
                const dir = sort?.key === c.key ? sort.dir : 0;
                return (
                  <th
                    key={c.key}
                    scope="col"
                    aria-sort={dir === 1 ? "ascending" : dir === -1 ? "descending" : "none"}
                    className={c.numeric ? "num" : undefined}
                  >
                    <button type="button" className="sort" onClick={() => toggle(c.key)}>
                      {c.label}
                      <span aria-hidden="true">{dir === 1 ? " ▲" : dir === -1 ? " ▼" : ""}</span>
                    </button>
                  </th>
                );
              })}
            </tr>
          </thead>
          <tbody>
            {padTop > 0 && (
              <tr aria-hidden="true" style={{ height: padTop }}>
                <td colSpan={columns.length} />
              </tr>
            )}
            {shown.map((r) => (
              <BodyRow key={rowKey(r)} row={r} columns={columns} className={props.rowClass?.(r)} height={virtual ? ROW_PX : undefined} />
            ))}
            {padBottom > 0 && (
              <tr aria-hidden="true" style={{ height: padBottom }}>
                <td colSpan={columns.length} />
              </tr>
            )}
            {sorted.length === 0 && (
              <tr>
                <td colSpan={columns.length} className="muted">
                  {props.empty ?? "Nothing yet."}
                </td>
              </tr>
            )}
          </tbody>
        </table>
      </div>
    </div>
  );
}
