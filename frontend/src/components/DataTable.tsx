// A table that sorts by any column (click or Enter on its header) and copies itself to the
// clipboard as CSV. With `virtual`, only the rows in view are in the DOM, so a list of
// thousands of studies scrolls without jank: a scroll step renders only the rows that come
// into view (each row is memoised on its data, the columns and its offset), and no row's
// layout depends on another's: the body is as tall as all its rows (ROW_PX each, the height
// the virtualiser assumes, so nothing is measured), each row sits at its offset by a
// transform, one grid line of the table's column template (widths from the columns, not
// from the rows in view), and is contained (styles.css, `table.virtual`), so a row coming
// into view is laid out alone and a row leaving moves nothing. The rows keep the table's
// roles, with aria-rowcount / aria-rowindex saying where in the whole list they are.
// Measured by bench/frontend.py (docs/dashboard.md).
import { useVirtualizer } from "@tanstack/react-virtual";
import { type CSSProperties, type ReactNode, memo, useMemo, useRef, useState } from "react";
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

/** a virtual table's row height, px: styles.css's `table.virtual tbody tr` says the same */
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
  /** a virtual row's index in the whole (sorted) list; its offset is index * ROW_PX */
  index?: number;
}

/** One body row; it renders again only when its row, the columns, its class or its place
 * change (a scroll step leaves the rows still in view alone). */
const BodyRow = memo(function BodyRow<T>({ row, columns, className, index }: RowProps<T>) {
  const virtual = index !== undefined;
  return (
    <tr
      className={className}
      style={virtual ? { transform: `translateY(${index * ROW_PX}px)` } : undefined}
      role={virtual ? "row" : undefined}
      aria-rowindex={virtual ? index + 2 : undefined}
    >
      {columns.map((c) => (
        <td key={c.key} className={c.numeric ? "num" : undefined} role={virtual ? "cell" : undefined}>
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
    // rows beyond the view each side: a scroll renders in its own event (flushSync), so a
    // wide margin only adds rows to every frame's layout and paint (4 measured better than 10)
    overscan: 4,
    enabled: virtual,
    initialRect: { width: 1000, height },
  });
  const items = virtual ? virtualizer.getVirtualItems() : null;
  // a virtual table's grid columns: a width or a share of the rest (as table-layout: fixed)
  const template = useMemo(
    () => ({ "--columns": columns.map((c) => c.width ?? "minmax(0, 1fr)").join(" ") }) as CSSProperties,
    [columns],
  );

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
        <table
          className={virtual ? "virtual" : undefined}
          style={virtual ? template : undefined}
          role={virtual ? "table" : undefined}
          aria-rowcount={virtual ? sorted.length + 1 : undefined}
        >
          <caption className="visually-hidden">{caption}</caption>
          <thead role={virtual ? "rowgroup" : undefined}>
            <tr role={virtual ? "row" : undefined} aria-rowindex={virtual ? 1 : undefined}>
              {columns.map((c) => {
                const dir = sort?.key === c.key ? sort.dir : 0;
                return (
                  <th
                    key={c.key}
                    scope="col"
                    role={virtual ? "columnheader" : undefined}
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
          <tbody role={virtual ? "rowgroup" : undefined} style={items && sorted.length ? { height: virtualizer.getTotalSize() } : undefined}>
            {items
              ? items.map((i) => {
                  const r = sorted[i.index];
                  return <BodyRow key={rowKey(r)} row={r} columns={columns} className={props.rowClass?.(r)} index={i.index} />;
                })
              : sorted.map((r) => <BodyRow key={rowKey(r)} row={r} columns={columns} className={props.rowClass?.(r)} />)}
            {sorted.length === 0 && (
              <tr className="empty" role={virtual ? "row" : undefined}>
                <td colSpan={columns.length} className="muted" role={virtual ? "cell" : undefined}>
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
