// The one way the component tests render: inside a QueryClient of the test's own that does
// not retry an API answer (a refused request shows at once). A request that got no answer at
// all (Node's fetch: "fetch failed", as when a keep-alive connection the API had just closed
// is reused on a loaded machine) is asked again, a few times and quickly, as the page's own
// client does (src/queryClient.ts) and as a browser does for such a connection.
import { QueryClient, QueryClientProvider } from "@tanstack/react-query";
import { render } from "@testing-library/react";
import type { ReactNode } from "react";
import { isNetworkError } from "../src/connection";

export function wrap(node: ReactNode) {
  const qc = new QueryClient({
    defaultOptions: { queries: { retry: (count, err) => isNetworkError(err) && count < 3, retryDelay: 200 } },
  });
  return render(<QueryClientProvider client={qc}>{node}</QueryClientProvider>);
}
