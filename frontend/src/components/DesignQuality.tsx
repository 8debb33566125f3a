// How well the previewed design supports the model, as the API judges it before any run
// (POST /studies/preview's `quality`, solver/design/quality.py): D- and G-efficiency, the
// largest VIF and leverage, the condition number, and the API's warnings (aliased terms,
// leverage 1, no residual degrees of freedom).
import type { PreviewOut } from "../api/client";
import { num } from "../format";

type Quality = PreviewOut["quality"];

/** The largest finite value of ``values`` with its key, or null when there is none. */
function largest(values: [string, number | null][]): [string, number] | null {
  let best: [string, number] | null = null;
  for (const [k, v] of values) if (v !== null && Number.isFinite(v) && (best === null || v > best[1])) best = [k, v];
  return best;
}

export function DesignQuality({ quality: q }: { quality: Quality }) {
  const vif = largest(Object.entries(q.vif));
  const lev = largest(q.leverage.map((h, i) => [String(i + 1), h]));
  const pct = (v: number | null) => (v === null ? "–" : `${num(v, 3)} %`);
  return (
    <section aria-labelledby="quality-heading">
      <h3 id="quality-heading">Design quality for the {q.model} model ({q.n_terms} terms, {q.n_runs} runs)</h3>
      <table className="kv" aria-label="Design quality">
        <tbody>
          <tr><th scope="row">D-efficiency</th><td>{pct(q.d_efficiency)}</td></tr>
          <tr><th scope="row">G-efficiency</th><td>{pct(q.g_efficiency)}</td></tr>
          <tr><th scope="row">Largest VIF</th><td>{vif ? `${num(vif[1], 3)} (${vif[0]})` : "–"}</td></tr>
          <tr><th scope="row">Largest leverage</th><td>{lev ? `${num(lev[1], 3)} (standard order ${lev[0]})` : "–"}</td></tr>
          <tr><th scope="row">Scaled prediction variance</th><td>{`${num(q.scaled_prediction_variance.min, 3)} to ${num(q.scaled_prediction_variance.max, 3)}, mean ${num(q.scaled_prediction_variance.mean, 3)}`}</td></tr>
          <tr><th scope="row">Condition number</th><td>{num(q.condition_number, 3)}</td></tr>
        </tbody>
      </table>
      {q.warnings.length > 0 && (
        <ul className="warnings" aria-label="Design warnings">
          {q.warnings.map((w, i) => <li key={i}>{w}</li>)}
        </ul>
      )}
    </section>
  );
}
