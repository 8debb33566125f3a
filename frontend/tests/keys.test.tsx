// The API keys page against the real API (tests/api-server.ts): list (no secrets), create
// (the secret shown once), revoke; the key in use only after its own warning, then signed out.
import { fireEvent, screen, within } from "@testing-library/react";
import { describe, expect, inject, it, vi } from "vitest";
import { setKey } from "../src/api/auth";
import { makeClient, unwrap } from "../src/api/client";
import { Keys } from "../src/pages/Keys";
import { wrap } from "./wrap";

vi.mock("../src/api/client", async (orig) => {
  const real = await orig<typeof import("../src/api/client")>();
  return { ...real, api: real.makeClient(inject("apiUrl")) };
});

const api = makeClient(inject("apiUrl"));


const rowOf = (text: string) => screen.getAllByRole("row").find((r) => r.textContent?.includes(text))!;

describe("the API keys page", () => {
  it("creates a key, shows its secret once, lists it without it and revokes it", async () => {
    setKey(inject("apiKey"));
    const mine = inject("apiKey").split("_")[1];
    wrap(<Keys onSignedOut={() => {}} />);
    await screen.findByText(`ddk_${mine}_…`, {}, { timeout: 10_000 });
    expect(rowOf(`ddk_${mine}_`)).toHaveTextContent("(this tab's key)");
    fireEvent.change(screen.getByLabelText("Label"), { target: { value: "vitest <b>ci</b>" } });
    fireEvent.click(screen.getByRole("button", { name: "Create key" }));
    const secret = (await screen.findByTestId("new-key", {}, { timeout: 10_000 })).textContent!;
    expect(secret).toMatch(/^ddk_[0-9a-f]{12}_\S+$/);
    expect(screen.getByRole("status", { name: "The new key" })).toHaveTextContent("shown only this once");
    const prefix = secret.split("_")[1];
    await screen.findByText(`ddk_${prefix}_…`, {}, { timeout: 10_000 });
    const table = screen.getByRole("table", { name: "API keys" });
    expect(table.textContent).not.toContain(secret.slice(17));
    expect(rowOf(`ddk_${prefix}_`)).toHaveTextContent("vitest <b>ci</b>"); // text, never HTML
    expect(rowOf(`ddk_${prefix}_`)).toHaveTextContent("never");
    // the secret is a working key
    expect((await fetch(`${inject("apiUrl")}/keys`, { headers: { "X-API-Key": secret } })).status).toBe(200);
    // revoked after the second press
    fireEvent.click(within(rowOf(`ddk_${prefix}_`)).getByRole("button", { name: "Revoke" }));
    fireEvent.click(within(rowOf(`ddk_${prefix}_`)).getByRole("button", { name: "Yes, revoke" }));
    await vi.waitFor(() => expect(rowOf(`ddk_${prefix}_`)).toHaveTextContent("revoked"), { timeout: 10_000 });
    expect(rowOf(`ddk_${mine}_`)).toHaveTextContent("active");
  });

  it("shows an admin every key with its owner, and makes one for another owner and role", async () => {
    setKey(inject("adminKey"));
    const user = inject("apiKey").split("_")[1];
    wrap(<Keys onSignedOut={() => {}} />);
    // the user's key is listed too, with its owner (only an admin sees an Owner column)
    await screen.findByText(`ddk_${user}_…`, {}, { timeout: 10_000 });
    const table = screen.getByRole("table", { name: "API keys" });
    expect(within(table).getByRole("columnheader", { name: /Owner/ })).toBeInTheDocument();
    expect(rowOf(`ddk_${user}_`)).toHaveTextContent("vitest");
    expect(rowOf(`ddk_${inject("adminKey").split("_")[1]}_`)).toHaveTextContent("(this tab's key)");
    fireEvent.change(screen.getByLabelText("Label"), { target: { value: "vitest for another" } });
    fireEvent.change(screen.getByLabelText("Role"), { target: { value: "admin" } });
    fireEvent.change(screen.getByLabelText("Owner"), { target: { value: "someone-else" } });
    fireEvent.click(screen.getByRole("button", { name: "Create key" }));
    const secret = (await screen.findByTestId("new-key", {}, { timeout: 10_000 })).textContent!;
    expect(screen.getByRole("status", { name: "The new key" })).toHaveTextContent("for someone-else");
    const prefix = secret.split("_")[1];
    await screen.findByText(`ddk_${prefix}_…`, {}, { timeout: 10_000 });
    expect(rowOf(`ddk_${prefix}_`)).toHaveTextContent("someone-else");
    expect(rowOf(`ddk_${prefix}_`)).toHaveTextContent("admin");
    // as the API has it: that owner's admin key
    const listed = unwrap(await api.GET("/keys")).find((k) => k.prefix === prefix);
    expect([listed?.owner, listed?.role]).toEqual(["someone-else", "admin"]);
    fireEvent.click(within(rowOf(`ddk_${prefix}_`)).getByRole("button", { name: "Revoke" }));
    fireEvent.click(within(rowOf(`ddk_${prefix}_`)).getByRole("button", { name: "Yes, revoke" }));
    await vi.waitFor(() => expect(rowOf(`ddk_${prefix}_`)).toHaveTextContent("revoked"), { timeout: 10_000 });
  });

  it("revokes the key in use only after saying it signs the tab out, then signs out", async () => {
    setKey(inject("apiKey"));
    const own = unwrap(await api.POST("/keys", { body: { label: "throwaway", role: "user", owner: null } }));
    setKey(own.key);
    const signedOut = vi.fn();
    wrap(<Keys onSignedOut={signedOut} />);
    await screen.findByText("(this tab's key)", {}, { timeout: 10_000 });
    const row = rowOf("(this tab's key)");
    expect(row).toHaveTextContent(`ddk_${own.prefix}_`);
    fireEvent.click(within(row).getByRole("button", { name: "Revoke" }));
    expect(within(row).getByRole("group")).toHaveTextContent("revoking it signs you out");
    fireEvent.click(within(row).getByRole("button", { name: "Yes, revoke" }));
    await vi.waitFor(() => expect(signedOut).toHaveBeenCalled(), { timeout: 10_000 });
    setKey(inject("apiKey"));
    const listed = unwrap(await api.GET("/keys"));
    expect(listed.find((k) => k.prefix === own.prefix)?.revoked_at).toBeTruthy();
  });
});
