// The lost-connection banner with the page's own QueryClient (src/queryClient.ts): a query
// that gets no answer raises it, "Retry now" asks again at once, and the answer lowers it.
import { QueryClientProvider, useQuery } from "@tanstack/react-query";
import { fireEvent, render, screen } from "@testing-library/react";
import { describe, expect, it } from "vitest";
import { ConnectionBanner } from "../src/components/ConnectionBanner";
import { makeQueryClient } from "../src/queryClient";

describe("the lost-connection banner", () => {
  it("rises when a request gets no answer, and Retry now asks again", async () => {
    let calls = 0;
    function Probe() {
      // no automatic retry here: only the button can ask again
      const q = useQuery({
        queryKey: ["probe"],
        retry: false,
        queryFn: async () => {
          calls += 1;
          // what fetch throws when nothing answers
          if (calls === 1) throw new TypeError("Failed to fetch");
          return "answered";
        },
      });
      return <p>{q.data ?? "waiting"}</p>;
    }
    render(
      <QueryClientProvider client={makeQueryClient()}>
        <ConnectionBanner />
        <Probe />
      </QueryClientProvider>,
    );
    expect(await screen.findByRole("alert")).toHaveTextContent("The connection to the API is lost");
    expect(calls).toBe(1);
    fireEvent.click(screen.getByRole("button", { name: "Retry now" }));
    expect(await screen.findByText("answered")).toBeInTheDocument();
    expect(calls).toBe(2);
    expect(screen.queryByRole("alert")).toBeNull();
  });
});
