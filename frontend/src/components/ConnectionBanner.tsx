// The lost-connection banner: raised while the API does not answer (src/queryClient.ts).
// The queries retry on their own with back-off (up to 10 s apart, 30 times); "Retry now"
// asks again at once, and is the way back after the last automatic retry.
import { useQueryClient } from "@tanstack/react-query";
import { useConnectionLost } from "../connection";

export function ConnectionBanner() {
  const lost = useConnectionLost();
  const qc = useQueryClient();
  if (!lost) return null;
  return (
    <div className="banner" role="alert">
      The connection to the API is lost. Retrying…{" "}
      <button type="button" className="small" onClick={() => void qc.refetchQueries({ type: "active" })}>
        Retry now
      </button>
    </div>
  );
}
