// A Plotly figure. plotly.js is imported on first use, so it sits in a chunk of its own and
// the first page never loads it. Every asset comes from the bundle (no CDN).
import { useEffect, useRef, useState } from "react";

type PlotlyModule = typeof import("plotly.js-dist-min");
let loading: Promise<PlotlyModule> | null = null;

export function loadPlotly(): Promise<PlotlyModule> {
  loading ??= import("plotly.js-dist-min").then((m) => ((m as unknown as { default?: PlotlyModule }).default ?? m) as PlotlyModule);
  return loading;
}

/** A user's text (a unit, a label) for a Plotly string: Plotly reads tags (<b>, <a href>,
 * <br>, ...) in titles, labels and hover text as markup, and entities in text as characters,
 * so escaping shows exactly what was typed and nothing a user typed becomes markup. */
export function plotText(s: string): string {
  return s.replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/>/g, "&gt;");
}

/** A user's text for a 3-D scene's axis title. WebGL scenes draw their titles another way
 * (vectorize-text): they read `<b>`, `<i>`, `<br>`, `<sub>` and `<sup>` as markup and decode
 * no entity, so plotText's `&lt;` would show as typed entities. A zero-width space after every
 * "<" makes no tag of it and shows the text as typed. */
export function plotText3d(s: string): string {
  return s.replace(/</g, "<\u200b");
}

export interface PlotProps {
  data: unknown[];
  layout?: Record<string, unknown>;
  label: string;
  onClick?: (point: { pointIndex: number; curveNumber: number }) => void;
  height?: number;
}

export function Plot({ data, layout, label, onClick, height = 340 }: PlotProps) {
  const el = useRef<HTMLDivElement>(null);
  const [error, setError] = useState<string | null>(null);
  useEffect(() => {
    let alive = true;
    const node = el.current;
    loadPlotly()
      .then((Plotly) => {
        if (!alive || !node) return;
        const full = { margin: { l: 55, r: 20, t: 36, b: 45 }, height, ...layout };
        Plotly.react(node, data as never, full as never, { displaylogo: false, responsive: true });
        if (onClick) {
          (node as unknown as { removeAllListeners?: (e: string) => void }).removeAllListeners?.("plotly_click");
          (node as unknown as { on: (e: string, f: (ev: { points: { pointIndex: number; curveNumber: number }[] }) => void) => void }).on(
            "plotly_click",
            (ev) => ev.points[0] && onClick(ev.points[0]),
          );
        }
      })
      .catch((e: Error) => setError(e.message));
    return () => {
      alive = false;
    };
  }, [data, layout, onClick, height]);
  useEffect(() => {
    const node = el.current;
    return () => {
      if (node) loadPlotly().then((P) => P.purge(node));
    };
  }, []);
  return (
    <figure className="plot">
      <figcaption className="visually-hidden">{label}</figcaption>
      <div ref={el} />
      {error && <p className="error">The plot failed: {error}</p>}
    </figure>
  );
}
