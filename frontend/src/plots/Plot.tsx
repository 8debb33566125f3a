// A Plotly figure. plotly.js is imported on first use, so it sits in a chunk of its own and
// the first page never loads it. Every asset comes from the bundle (no CDN).
import { type KeyboardEvent, type RefObject, useEffect, useRef, useState } from "react";
import { type Camera, DEFAULT_CAMERA, STEP_DEG, ZOOM, cameraOf, describeCamera, rotate, zoom } from "../model/camera";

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
  /** a 3-D scene: buttons (and arrow, +/- keys on them) that turn and zoom its camera */
  cameraControls?: boolean;
}

type PlotNode = HTMLDivElement & { _fullLayout?: { scene?: { camera?: unknown } } };

/** The scene's camera as Plotly has it now (after any drag), else the default. */
function currentCamera(node: PlotNode | null): Camera {
  return cameraOf(node?._fullLayout?.scene?.camera ?? DEFAULT_CAMERA);
}

export function Plot({ data, layout, label, onClick, height = 340, cameraControls = false }: PlotProps) {
  const el = useRef<PlotNode>(null);
  const [error, setError] = useState<string | null>(null);
  useEffect(() => {
    let alive = true;
    const node = el.current;
    loadPlotly()
      .then((Plotly) => {
        if (!alive || !node) return;
        const full: Record<string, unknown> = { margin: { l: 55, r: 20, t: 36, b: 45 }, height, ...layout };
        // a new figure for the same scene (a slider moved) keeps the camera where the user
        // turned it, by drag or by key, unless the figure sets one
        const scene = layout?.scene as Record<string, unknown> | undefined;
        const had = node._fullLayout?.scene?.camera;
        if (scene && !scene.camera && had) full.scene = { ...scene, camera: cameraOf(had) };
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
      {cameraControls && <CameraControls node={el} label={label} />}
      {error && <p className="error">The plot failed: {error}</p>}
    </figure>
  );
}

/** Turn and zoom a 3-D scene without a mouse: each button moves the camera one step
 * (Plotly.relayout of scene.camera, from where it is now, so a drag and the keys combine);
 * on any of them the arrow keys turn, + and - zoom, Home resets. What the camera shows is
 * announced in a live region. */
function CameraControls({ node, label }: { node: RefObject<PlotNode | null>; label: string }) {
  const [said, setSaid] = useState("");
  const move = (to: (c: Camera) => Camera) => {
    const n = node.current;
    if (!n) return;
    const next = to(currentCamera(n));
    loadPlotly()
      .then((Plotly) => Plotly.relayout(n, { "scene.camera": next } as never))
      .then(() => setSaid(`View: ${describeCamera(next)}`))
      .catch(() => setSaid("The view could not be changed."));
  };
  const actions: [string, string, (c: Camera) => Camera][] = [
    ["Turn left", "←", (c) => rotate(c, -STEP_DEG, 0)],
    ["Turn right", "→", (c) => rotate(c, STEP_DEG, 0)],
    ["Tilt up", "↑", (c) => rotate(c, 0, STEP_DEG)],
    ["Tilt down", "↓", (c) => rotate(c, 0, -STEP_DEG)],
    ["Zoom in", "+", (c) => zoom(c, ZOOM)],
    ["Zoom out", "−", (c) => zoom(c, 1 / ZOOM)],
    ["Reset view", "⟲", () => cameraOf(DEFAULT_CAMERA)],
  ];
  const keys: Record<string, (c: Camera) => Camera> = {
    ArrowLeft: actions[0][2], ArrowRight: actions[1][2], ArrowUp: actions[2][2], ArrowDown: actions[3][2],
    "+": actions[4][2], "=": actions[4][2], "-": actions[5][2], Home: actions[6][2],
  };
  const onKey = (e: KeyboardEvent<HTMLDivElement>) => {
    const to = keys[e.key];
    if (!to || e.altKey || e.ctrlKey || e.metaKey) return;
    e.preventDefault();
    move(to);
  };
  return (
    <div className="camera" role="group" aria-label={`View of ${label}`} aria-describedby={`${idOf(label)}-keys`} onKeyDown={onKey}>
      {actions.map(([name, glyph, to]) => (
        <button key={name} type="button" className="small" aria-label={name} title={name} onClick={() => move(to)}>
          {glyph}
        </button>
      ))}
      <span id={`${idOf(label)}-keys`} className="muted small-text">
        On these buttons: arrow keys turn, + and − zoom, Home resets.
      </span>
      <span role="status" className="visually-hidden">
        {said}
      </span>
    </div>
  );
}

const idOf = (label: string) => `cam-${label.replace(/[^A-Za-z0-9]+/g, "-")}`;
