import { useQuery } from "@tanstack/react-query";
import { type AnalysisOut, ApiError, api, unwrap } from "../../api/client";

/** The latest analysis; none yet (404) is null, not an error. */
export function useAnalysis(id: number, state: string | undefined) {
  return useQuery<AnalysisOut | null>({
    queryKey: ["analysis", id],
    enabled: state !== undefined,
    queryFn: async () => {
      try {
        return unwrap(await api.GET("/studies/{study_id}/analysis", { params: { path: { study_id: id } } }));
      } catch (e) {
        if (e instanceof ApiError && e.status === 404) return null;
        throw e;
      }
    },
    refetchInterval: state === "analysing" ? 2000 : false,
  });
}

export type AnalysisQuery = ReturnType<typeof useAnalysis>;
