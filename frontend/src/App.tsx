// The frame: sign-in gate, navigation, the lost-connection banner and the page.
import { useQueryClient } from "@tanstack/react-query";
import { lazy, Suspense, useState } from "react";
import { clearKey, getKey } from "./api/auth";
import { ConnectionBanner } from "./components/ConnectionBanner";
import { NewStudy } from "./pages/NewStudy";
import { Keys } from "./pages/Keys";
import { Schedules } from "./pages/Schedules";
import { SignIn } from "./pages/SignIn";
import { Studies } from "./pages/Studies";
import { href, useRoute } from "./router";

// the study page pulls in the analysis views; Plotly itself loads later still, on a plot
const StudyPage = lazy(() => import("./pages/Study"));

export function App() {
  const [key, setKeyState] = useState(getKey());
  const route = useRoute();
  const qc = useQueryClient();

  if (!key) return <SignIn onSignedIn={() => setKeyState(getKey())} />;

  function signOut() {
    clearKey();
    qc.clear();
    setKeyState(null);
  }

  const current = route.page;
  return (
    <>
      <a className="skip" href="#main">
        Skip to content
      </a>
      <header className="top">
        <span className="brand">demdoe</span>
        <nav aria-label="Main">
          <a href={href({ page: "studies" })} aria-current={current === "studies" ? "page" : undefined}>
            Studies
          </a>
          <a href={href({ page: "new" })} aria-current={current === "new" ? "page" : undefined}>
            New study
          </a>
          <a href={href({ page: "schedules" })} aria-current={current === "schedules" ? "page" : undefined}>
            Schedules
          </a>
          <a href={href({ page: "keys" })} aria-current={current === "keys" ? "page" : undefined}>
            API keys
          </a>
        </nav>
        <button type="button" className="small" onClick={signOut}>
          Sign out
        </button>
      </header>
      <ConnectionBanner />
      <main id="main" tabIndex={-1}>
        {route.page === "studies" && <Studies />}
        {route.page === "new" && <NewStudy from={route.from} />}
        {route.page === "schedules" && <Schedules />}
        {route.page === "keys" && <Keys onSignedOut={signOut} />}
        {route.page === "study" && (
          <Suspense fallback={<p>Loading…</p>}>
            <StudyPage id={route.id} tab={route.tab} />
          </Suspense>
        )}
      </main>
    </>
  );
}
