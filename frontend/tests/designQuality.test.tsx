// The design's quality beside the run sheet, as the real API's preview judges it
// (POST /studies/preview `quality`): its figures shown, and its warnings when the design
// cannot estimate the model (a quadratic on two levels: the squares are the intercept).
import { render, screen, within } from "@testing-library/react";
import { describe, expect, inject, it } from "vitest";
import { setKey } from "../src/api/auth";
import { makeClient, unwrap } from "../src/api/client";
import { DesignQuality } from "../src/components/DesignQuality";
import { num } from "../src/format";
import { type FormState, toDocument } from "../src/model/studyForm";
import { surrogateForm } from "./surrogateStudy";

const api = makeClient(inject("apiUrl"));

async function preview(design: Partial<FormState["design"]>, order: string) {
  setKey(inject("apiKey"));
  const f = surrogateForm("vitest quality");
  Object.assign(f.design, design);
  f.order = order;
  const { doc, errors } = toDocument(f);
  expect(errors).toEqual([]);
  return unwrap(await api.POST("/studies/preview", { body: doc as never }));
}

/** The value cell of the quality table's row ``name``. */
function value(name: string): string {
  const table = screen.getByRole("table", { name: "Design quality" });
  return within(table).getByRole("rowheader", { name }).nextElementSibling?.textContent ?? "";
}

describe("the design quality of the preview", () => {
  it("shows the API's judgement of a Box-Behnken for the quadratic an auto order may pick", async () => {
    const p = await preview({ type: "box_behnken" }, "auto");
    const q = p.quality;
    expect([q.model, q.n_runs, q.leverage.length]).toEqual(["quadratic", p.n_runs, p.n_runs]);
    render(<DesignQuality quality={q} />);
    screen.getByRole("heading", { name: `Design quality for the quadratic model (10 terms, ${p.n_runs} runs)` });
    expect(value("D-efficiency")).toBe(`${num(q.d_efficiency, 3)} %`);
    expect(value("G-efficiency")).toBe(`${num(q.g_efficiency, 3)} %`);
    const vifs = Object.values(q.vif).filter((v): v is number => v !== null);
    expect(value("Largest VIF")).toContain(num(Math.max(...vifs), 3));
    const levs = q.leverage.filter((h): h is number => h !== null);
    expect(value("Largest leverage")).toContain(num(Math.max(...levs), 3));
    expect(screen.queryByRole("list", { name: "Design warnings" })).toBeNull();
  });

  it("shows the API's warnings for a model the design cannot estimate", async () => {
    const p = await preview({ type: "full_factorial", levels: "2", center_points: "0" }, "2fi");
    render(<DesignQuality quality={p.quality} />);
    expect(p.quality.warnings).toEqual([]);
    const bad = await preview({ type: "full_factorial", levels: "2", center_points: "4" }, "quadratic");
    expect(bad.quality.aliased.length).toBeGreaterThan(0);
    render(<DesignQuality quality={bad.quality} />);
    const warnings = within(screen.getByRole("list", { name: "Design warnings" })).getAllByRole("listitem").map((li) => li.textContent);
    expect(warnings).toEqual(bad.quality.warnings);
    expect(warnings.some((w) => w?.includes("aliased terms"))).toBe(true);
    expect(screen.getAllByRole("table", { name: "Design quality" })[1]).toHaveTextContent("D-efficiency0 %");
  });
});
