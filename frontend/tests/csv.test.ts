import { describe, expect, it } from "vitest";
import { toCsv } from "../src/csv";

describe("toCsv", () => {
  it("quotes what a spreadsheet would misread and leaves the rest", () => {
    const text = toCsv(["name", "value"], [["a,b", 1.5], ['say "hi"', null], ["two\nlines", Number.NaN]]);
    expect(text).toBe('name,value\r\n"a,b",1.5\r\n"say ""hi""",\r\n"two\nlines",\r\n');
  });
});
