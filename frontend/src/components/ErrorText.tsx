// The API's {field, message, hint} as text (never as HTML).
import { ApiError } from "../api/client";

export function ErrorText({ error }: { error: unknown }) {
  if (!error) return null;
  const e = error instanceof ApiError ? error : null;
  const message = e ? e.message : error instanceof Error ? error.message : String(error);
  return (
    <p className="error" role="alert">
      {e?.field ? <strong>{e.field}: </strong> : null}
      {message}
      {e?.hint ? <span className="hint"> ({e.hint})</span> : null}
    </p>
  );
}
