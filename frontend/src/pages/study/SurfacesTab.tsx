// Response surfaces: 3-D surface and contour for any two factors, the others on sliders,
// the design points overlaid; the hover shows the prediction at the cursor.
import { useMemo, useState } from "react";
import type { StudyOut } from "../../api/client";
import { num } from "../../format";
import type { AnalysisDoc, FactorDoc } from "../../model/analysis";
import { intervalModel } from "../../model/intervals";
import { grid, modelOf, toActual, toCoded } from "../../model/surface";
import { Plot, plotText, plotText3d } from "../../plots/Plot";
import { AnalysisState, ResponsePicker } from "./AnalysisTab";
import { useRuns } from "./RunsTab";
import type { AnalysisQuery } from "./useAnalysis";

export function SurfacesTab({ study, analysis }: { study: StudyOut; analysis: AnalysisQuery }) {
  return <AnalysisState analysis={analysis}>{(doc) => <Surfaces study={study} doc={doc} />}</AnalysisState>;
}

function Surfaces({ study, doc }: { study: StudyOut; doc: AnalysisDoc }) {
  const factors = useMemo(() => (study.document.factors ?? []) as FactorDoc[], [study.document.factors]);
  const names = Object.keys(doc.responses);
  const [response, setResponse] = useState(names[0]);
  const [x, setX] = useState(factors[0]?.name);
  const [y, setY] = useState(factors[1]?.name ?? factors[0]?.name);
  const [fixed, setFixed] = useState<Record<string, number>>(() => Object.fromEntries(factors.map((f) => [f.name, 0])));
  const runs = useRuns(study.id);
  const r = doc.responses[response] ?? doc.responses[names[0]];
  const fx = factors.find((f) => f.name === x)!;
  const fy = factors.find((f) => f.name === y)!;

  const figure = useMemo(() => {
    if (!fx || !fy || fx === fy) return null;
    const model = modelOf(r, factors);
    const { xs, z } = grid(model, fx.name, fy.name, fixed);
    const ax = xs.map((c) => toActual(fx, c));
    const ay = xs.map((c) => toActual(fy, c));
    const pts = (runs.data ?? []).filter((run) => run.result && run.result[r.response] !== undefined);
    const px = pts.map((p) => p.factors[fx.name]);
    const py = pts.map((p) => p.factors[fy.name]);
    const pz = pts.map((p) => p.result![r.response]);
    // the 95 % prediction interval at every grid point, from the runs the fit used (their
    // factors coded as the analysis codes them); none when a run is missing
    let pi: [number, number][][] | null;
    let piNote = "";
    try {
      const coded = new Map((runs.data ?? []).map((run) => [String(run.run_no), Object.fromEntries(factors.map((f) => [f.name, toCoded(f, run.factors[f.name])]))]));
      const im = intervalModel(r, factors, coded);
      pi = xs.map((cy) => xs.map((cx) => {
        const at = im.at({ ...fixed, [fx.name]: cx, [fy.name]: cy });
        return [at.low, at.high] as [number, number];
      }));
    } catch (e) {
      pi = null;
      piNote = `No prediction interval at the cursor: ${(e as Error).message}.`;
    }
    const piText = pi ? "<br>95% PI %{customdata[0]:.4g} to %{customdata[1]:.4g}" : "";
    const hover = `${fx.name} %{x:.4g}<br>${fy.name} %{y:.4g}<br>${r.response} %{z:.4g}${piText}<extra>predicted</extra>`;
    const label = (f: FactorDoc) => `${f.name}${f.unit ? ` (${f.unit})` : ""}`;
    const unit = (f: FactorDoc) => plotText(label(f));
    const unit3d = (f: FactorDoc) => plotText3d(label(f));
    return {
      surface: [
        { type: "surface", x: ax, y: ay, z, customdata: pi ?? undefined, colorscale: "Viridis", hovertemplate: hover, colorbar: { title: { text: r.response } } },
        { type: "scatter3d", mode: "markers", x: px, y: py, z: pz, marker: { size: 4, color: "#a4161a" }, name: "design points", hovertemplate: `measured %{z:.4g}<extra>run</extra>` },
      ],
      surfaceLayout: { title: { text: `${r.response}: surface` }, scene: { xaxis: { title: { text: unit3d(fx) } }, yaxis: { title: { text: unit3d(fy) } }, zaxis: { title: { text: r.response } } }, showlegend: false },
      contour: [
        { type: "contour", x: ax, y: ay, z, customdata: pi ?? undefined, colorscale: "Viridis", contours: { showlabels: true }, hovertemplate: hover },
        { type: "scatter", mode: "markers", x: px, y: py, marker: { color: "#a4161a", size: 8, symbol: "circle-open" }, name: "design points", hoverinfo: "skip" },
      ],
      piNote,
      contourLayout: { title: { text: `${r.response}: contour` }, xaxis: { title: { text: unit(fx) } }, yaxis: { title: { text: unit(fy) } }, showlegend: false },
    };
  }, [r, factors, fx, fy, fixed, runs.data]);

  const pick = (id: string, label: string, value: string | undefined, set: (v: string) => void) => (
    <div className="field">
      <label htmlFor={id}>{label}</label>
      <select id={id} value={value} onChange={(e) => set(e.target.value)}>
        {factors.map((f) => <option key={f.name}>{f.name}</option>)}
      </select>
    </div>
  );
  if (factors.length < 2) return <p className="muted">A surface needs two factors; this study has one.</p>;
  return (
    <section>
      <div className="row">
        <ResponsePicker id="surface-response" names={names} value={r.response} onChange={setResponse} />
        {pick("surface-x", "X axis", x, setX)}
        {pick("surface-y", "Y axis", y, setY)}
        {factors
          .filter((f) => f.name !== x && f.name !== y)
          .map((f) => (
            <div className="field" key={f.name}>
              <label htmlFor={`slider-${f.name}`}>
                {f.name} = {num(toActual(f, fixed[f.name] ?? 0))} {f.unit ?? ""}
              </label>
              <input
                id={`slider-${f.name}`}
                type="range"
                min={-1}
                max={1}
                step={0.05}
                value={fixed[f.name] ?? 0}
                onChange={(e) => setFixed({ ...fixed, [f.name]: Number(e.target.value) })}
              />
            </div>
          ))}
      </div>
      {x === y && <p className="error" role="alert">Choose two different factors.</p>}
      {figure?.piNote && <p className="muted">{figure.piNote}</p>}
      {figure && (
        <div className="plots">
          <Plot label={`${r.response} response surface over ${x} and ${y}`} data={figure.surface} layout={figure.surfaceLayout} height={460} cameraControls />
          <Plot label={`${r.response} contour over ${x} and ${y}`} data={figure.contour} layout={figure.contourLayout} height={460} />
        </div>
      )}
    </section>
  );
}
