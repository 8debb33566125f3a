// Sign-in against the real API (tests/api-server.ts): a wrong key says so and is not kept.
import { fireEvent, render, screen } from "@testing-library/react";
import { describe, expect, inject, it, vi } from "vitest";
import { getKey } from "../src/api/auth";
import { SignIn } from "../src/pages/SignIn";

// the page asks its own origin; in the test that is the API started for the run
vi.mock("../src/api/client", async (orig) => {
  const real = await orig<typeof import("../src/api/client")>();
  return { ...real, api: real.makeClient(inject("apiUrl")) };
});

describe("SignIn", () => {
  it("refuses a wrong key with a message and keeps nothing", async () => {
    const done = vi.fn();
    render(<SignIn onSignedIn={done} />);
    fireEvent.change(screen.getByLabelText("API key"), { target: { value: "ddk_wrong" } });
    fireEvent.click(screen.getByRole("button", { name: "Sign in" }));
    expect(await screen.findByRole("alert")).toHaveTextContent("That API key was not accepted.");
    expect(getKey()).toBeNull();
    expect(done).not.toHaveBeenCalled();
  });

  it("keeps a good key for the tab", async () => {
    const done = vi.fn();
    render(<SignIn onSignedIn={done} />);
    fireEvent.change(screen.getByLabelText("API key"), { target: { value: inject("apiKey") } });
    fireEvent.click(screen.getByRole("button", { name: "Sign in" }));
    await vi.waitFor(() => expect(done).toHaveBeenCalled());
    expect(sessionStorage.getItem("demdoe.apiKey")).toBe(inject("apiKey"));
  });
});
