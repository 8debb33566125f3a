// The one QueryClient of the page (main.tsx), wired to the lost-connection banner: a request
// that gets no answer raises it, the next answer lowers it; queries retry on their own with
// back-off (a 4xx is an answer and is not asked again). tests/connection.test.tsx uses it.
import { MutationCache, QueryCache, QueryClient } from "@tanstack/react-query";
import { ApiError } from "./api/client";
import { isNetworkError, setLost } from "./connection";

export function makeQueryClient(): QueryClient {
  const queryClient = new QueryClient({
    queryCache: new QueryCache({
      onError: (err) => setLost(isNetworkError(err)),
      onSuccess: () => setLost(false),
    }),
    mutationCache: new MutationCache({ onError: (err) => setLost(isNetworkError(err)) }),
    defaultOptions: {
      queries: {
        // an API answer (4xx) will not change by asking again; a lost connection may
        retry: (count, err) => !(err instanceof ApiError) && count < 30,
        retryDelay: (n) => Math.min(1000 * 2 ** n, 10_000),
        refetchOnWindowFocus: false,
      },
    },
  });
  // A query that fails while it is still retrying raises the banner at once (onError above
  // comes only after the last retry); the next answer lowers it.
  queryClient.getQueryCache().subscribe((event) => {
    if (event.type !== "updated") return;
    if (event.action.type === "failed") setLost(isNetworkError(event.action.error));
    if (event.action.type === "success") setLost(false);
  });
  return queryClient;
}
