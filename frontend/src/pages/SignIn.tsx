// Sign in with an API key: the key is checked against the API before it is kept.
import { type FormEvent, useState } from "react";
import { clearKey, setKey } from "../api/auth";
import { ApiError, api, unwrap } from "../api/client";

export function SignIn({ onSignedIn }: { onSignedIn: () => void }) {
  const [value, setValue] = useState("");
  const [error, setError] = useState<string | null>(null);
  const [busy, setBusy] = useState(false);

  async function submit(e: FormEvent) {
    e.preventDefault();
    setError(null);
    const key = value.trim();
    if (!key) {
      setError("Enter an API key (demdoe apikey create --owner NAME prints one).");
      return;
    }
    setBusy(true);
    setKey(key);
    try {
      unwrap(await api.GET("/studies", { params: { query: { limit: 1 } } }));
      onSignedIn();
    } catch (err) {
      clearKey();
      if (err instanceof ApiError && err.status === 401) setError("That API key was not accepted.");
      else if (err instanceof ApiError) setError(err.message);
      else setError("The API does not answer; is the service running?");
    } finally {
      setBusy(false);
    }
  }

  return (
    <main id="main" className="signin">
      <h1>demdoe</h1>
      <p className="muted">Design-of-experiments studies for DEM machines.</p>
      <form onSubmit={submit} noValidate>
        <label htmlFor="api-key">API key</label>
        <input
          id="api-key"
          type="password"
          autoComplete="current-password"
          value={value}
          onChange={(e) => setValue(e.target.value)}
          aria-describedby={error ? "signin-error" : undefined}
          aria-invalid={error ? true : undefined}
        />
        <button type="submit" disabled={busy}>
          Sign in
        </button>
        {error && (
          <p id="signin-error" className="error" role="alert">
            {error}
          </p>
        )}
      </form>
      <p className="muted small-text">The key is kept for this browser tab only.</p>
    </main>
  );
}
