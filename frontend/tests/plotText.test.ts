import { describe, expect, it } from "vitest";
import { plotText, plotText3d } from "../src/plots/Plot";

describe("plotText", () => {
  it("escapes what Plotly would read as markup or entities, and only that", () => {
    expect(plotText('clearance (<i>cm</i>)')).toBe("clearance (&lt;i&gt;cm&lt;/i&gt;)");
    expect(plotText('<a href="https://example.org">x</a><br>')).toBe('&lt;a href="https://example.org"&gt;x&lt;/a&gt;&lt;br&gt;');
    expect(plotText("&lt; & m/s %")).toBe("&amp;lt; &amp; m/s %");
  });

  it("breaks every tag a 3-D scene's title would read, keeping the text as typed", () => {
    const typed = "clearance (<i>cm</i>) <b>x</b><br><sub>1</sub><sup>2</sup> &lt;";
    const out = plotText3d(typed);
    // vectorize-text's tags, matched as exact strings: none is left
    for (const tag of ["<i>", "</i>", "<b>", "</b>", "<br>", "<sub>", "</sub>", "<sup>", "</sup>"]) expect(out).not.toContain(tag);
    // only zero-width spaces added: what shows is what was typed, entities too
    expect(out.replace(/\u200b/g, "")).toBe(typed);
  });
});
