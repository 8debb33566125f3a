import { describe, expect, it } from "vitest";
import { plotText } from "../src/plots/Plot";

describe("plotText", () => {
  it("escapes what Plotly would read as markup or entities, and only that", () => {
    expect(plotText('clearance (<i>cm</i>)')).toBe("clearance (&lt;i&gt;cm&lt;/i&gt;)");
    expect(plotText('<a href="https://example.org">x</a><br>')).toBe('&lt;a href="https://example.org"&gt;x&lt;/a&gt;&lt;br&gt;');
    expect(plotText("&lt; & m/s %")).toBe("&amp;lt; &amp; m/s %");
  });
});
