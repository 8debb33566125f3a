// Study queries and actions shared by the pages.
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { type StudyOut, api, unwrap } from "./client";

const PAGE = 200; // the API's largest page

/** Every study the key may see (the API pages by 200), newest first. */
export async function allStudies(state?: string): Promise<StudyOut[]> {
  const out: StudyOut[] = [];
  for (let offset = 0; ; offset += PAGE) {
    const query: Record<string, unknown> = { limit: PAGE, offset };
    if (state) query.state = state;
    const page = unwrap(
      await api.GET("/studies", { params: { query: query as { limit: number; offset: number } } }),
    );
    out.push(...page.items);
    if (out.length >= page.total || page.items.length === 0) return out;
  }
}

export function useStudies(state?: string) {
  return useQuery({
    queryKey: ["studies", state ?? ""],
    queryFn: () => allStudies(state),
    // poll while something runs; a long list less often (each poll reads every page)
    refetchInterval: (q) => {
      const data = q.state.data ?? [];
      if (!data.some((s) => s.state === "running" || s.state === "analysing")) return false;
      return Math.max(3000, data.length * 15);
    },
  });
}

export function useStudyActions() {
  const qc = useQueryClient();
  const refresh = () => qc.invalidateQueries({ queryKey: ["studies"] });
  const cancel = useMutation({
    mutationFn: async (id: number) =>
      unwrap(await api.POST("/studies/{study_id}/cancel", { params: { path: { study_id: id } } })),
    onSuccess: (s) => {
      qc.setQueryData(["study", s.id], s);
      refresh();
    },
  });
  const remove = useMutation({
    mutationFn: async (id: number) => {
      const res = await api.DELETE("/studies/{study_id}", { params: { path: { study_id: id } } });
      unwrap(res);
      return id;
    },
    onSuccess: refresh,
  });
  const clone = useMutation({
    mutationFn: async (args: { id: number; changes?: Record<string, unknown>; name?: string }) =>
      unwrap(
        await api.POST("/studies/{study_id}/clone", {
          params: { path: { study_id: args.id } },
          body: { changes: args.changes ?? {}, name: args.name ?? null },
        }),
      ),
    onSuccess: refresh,
  });
  return { cancel, remove, clone };
}
