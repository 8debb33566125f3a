// API keys: the caller's keys (an admin's: everyone's) with label, prefix, created and last
// used, never a secret; a new key's secret is shown once, here; revoke, the key in use only
// after a warning that it signs this tab out. GET/POST/DELETE /keys (api/routes/keys.py).
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState } from "react";
import { ApiError, type KeyCreated, type KeyOut, api, unwrap } from "../api/client";
import { ConfirmButton } from "../components/Confirm";
import { type Column, DataTable } from "../components/DataTable";
import { ErrorText } from "../components/ErrorText";
import { when } from "../format";

export function Keys({ onSignedOut }: { onSignedOut: () => void }) {
  const qc = useQueryClient();
  const list = useQuery({ queryKey: ["keys"], queryFn: async () => unwrap(await api.GET("/keys")) });
  const refresh = () => qc.invalidateQueries({ queryKey: ["keys"] });
  const [label, setLabel] = useState("");
  const [role, setRole] = useState<"user" | "admin">("user");
  const [owner, setOwner] = useState("");
  const [made, setMade] = useState<KeyCreated | null>(null);
  const [copied, setCopied] = useState<string | null>(null);
  const admin = list.data?.find((k) => k.current)?.role === "admin";

  const create = useMutation({
    mutationFn: async () =>
      unwrap(
        await api.POST("/keys", {
          body: { label: label.trim() || null, role, owner: admin && owner.trim() ? owner.trim() : null },
        }),
      ),
    onSuccess: (k) => {
      setMade(k);
      setCopied(null);
      setLabel("");
      refresh();
    },
  });
  const revoke = useMutation({
    mutationFn: async (k: KeyOut) => {
      unwrap(await api.DELETE("/keys/{prefix}", { params: { path: { prefix: k.prefix }, query: { confirm_current: k.current } } }));
      return k;
    },
    onSuccess: (k) => (k.current ? onSignedOut() : refresh()),
  });
  const err = create.error instanceof ApiError ? create.error : null;
  const errAt = (f: string) => (err?.field === f ? err : null);
  const fieldError = (f: string) => {
    const e = errAt(f);
    return e ? (
      <span id={`key-${f}-error`} className="field-error" role="alert">
        {e.message}
        {e.hint ? <span className="hint"> ({e.hint})</span> : null}
      </span>
    ) : null;
  };

  const columns: Column<KeyOut>[] = [
    { key: "prefix", label: "Key", value: (k) => k.prefix, render: (k) => <code>ddk_{k.prefix}_…</code> },
    { key: "label", label: "Label", value: (k) => k.label ?? "", render: (k) => (k.current ? <>{k.label ?? "–"} <strong>(this tab's key)</strong></> : k.label ?? "–") },
    ...(admin ? [{ key: "owner", label: "Owner", value: (k: KeyOut) => k.owner }] : []),
    { key: "role", label: "Role", value: (k) => k.role },
    { key: "created", label: "Created", value: (k) => k.created_at, render: (k) => when(k.created_at) },
    { key: "used", label: "Last used", value: (k) => k.last_used_at ?? null, render: (k) => (k.last_used_at ? when(k.last_used_at) : "never") },
    { key: "state", label: "State", value: (k) => (k.revoked_at ? "revoked" : "active"), render: (k) => (k.revoked_at ? `revoked ${when(k.revoked_at)}` : "active") },
    {
      key: "actions",
      label: "Actions",
      value: () => null,
      render: (k) =>
        k.revoked_at ? null : (
          <ConfirmButton
            label="Revoke"
            question={k.current ? "This is the key this tab is signed in with: revoking it signs you out. Revoke it?" : `Revoke ddk_${k.prefix}? Anything using it stops working.`}
            onConfirm={() => revoke.mutate(k)}
          />
        ),
    },
  ];

  return (
    <section>
      <h1>API keys</h1>
      <p className="muted">Keys are stored hashed: a key's secret is shown once, when it is made, and never again.</p>
      <form
        className="row"
        onSubmit={(e) => {
          e.preventDefault();
          create.mutate();
        }}
      >
        <div className={`field ${errAt("label") ? "has-error" : ""}`}>
          <label htmlFor="key-label">Label</label>
          <input id="key-label" value={label} placeholder="what it is for, e.g. CI" maxLength={200} onChange={(e) => setLabel(e.target.value)} aria-invalid={errAt("label") ? true : undefined} aria-describedby={errAt("label") ? "key-label-error" : undefined} />
          {fieldError("label")}
        </div>
        {admin && (
          <>
            <div className={`field ${errAt("role") ? "has-error" : ""}`}>
              <label htmlFor="key-role">Role</label>
              <select id="key-role" value={role} onChange={(e) => setRole(e.target.value as "user" | "admin")}>
                <option value="user">user</option>
                <option value="admin">admin</option>
              </select>
              {fieldError("role")}
            </div>
            <div className={`field ${errAt("owner") ? "has-error" : ""}`}>
              <label htmlFor="key-owner">Owner</label>
              <input id="key-owner" value={owner} placeholder="yourself" onChange={(e) => setOwner(e.target.value)} />
              {fieldError("owner")}
            </div>
          </>
        )}
        <button type="submit" disabled={create.isPending}>
          Create key
        </button>
      </form>
      {create.error && !["label", "role", "owner"].includes(err?.field ?? "") && <ErrorText error={create.error} />}
      {made && (
        <div className="card secret" role="status" aria-label="The new key">
          <p>
            New key{made.label ? ` “${made.label}”` : ""} for {made.owner}. <strong>Copy it now: it is shown only this once.</strong>
          </p>
          <code data-testid="new-key">{made.key}</code>{" "}
          <button
            type="button"
            className="small"
            onClick={() =>
              navigator.clipboard.writeText(made.key).then(
                () => setCopied("Copied."),
                () => setCopied("The browser refused the clipboard"),
              )
            }
          >
            Copy key
          </button>{" "}
          <button type="button" className="small" onClick={() => setMade(null)}>
            Done
          </button>
          {copied && <span className="muted"> {copied}</span>}
        </div>
      )}
      <ErrorText error={list.error ?? revoke.error} />
      <DataTable caption="API keys" columns={columns} rows={list.data ?? []} rowKey={(k) => k.prefix} empty="No keys." />
    </section>
  );
}
