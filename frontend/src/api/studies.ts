// Study queries and actions shared by the pages.
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState } from "react";
import { isNetworkError } from "../connection";
import { type StudyOut, api, unwrap } from "./client";
import { IDEMPOTENCY_HEADER, Submission } from "./idempotency";

const PAGE = 200; // the API's largest page

type Client = typeof api;

/** Every study the key may see (the API pages by 200), newest first. */
export async function allStudies(state?: string, client: Client = api): Promise<StudyOut[]> {
  const out: StudyOut[] = [];
  for (let offset = 0; ; offset += PAGE) {
    const query: Record<string, unknown> = { limit: PAGE, offset };
    if (state) query.state = state;
    const page = unwrap(
      await client.GET("/studies", { params: { query: query as { limit: number; offset: number } } }),
    );
    out.push(...page.items);
    if (out.length >= page.total || page.items.length === 0) return out;
  }
}

export function useStudies(state?: string) {
  return useQuery({
    queryKey: ["studies", state ?? ""],
    queryFn: () => allStudies(state),
    refetchInterval: (q) => listPollMs(q.state.data ?? []),
  });
}

/** How often the studies list asks again: while something runs, or a study has runs still
 * open (a run that was running when its study was cancelled settles a moment later, and the
 * list would keep its old counts); a long list less often (each poll reads every page). */
export function listPollMs(studies: readonly StudyOut[]): number | false {
  const open = (s: StudyOut) => (s.progress.counts.running ?? 0) + (s.progress.counts.queued ?? 0) > 0;
  if (!studies.some((s) => s.state === "running" || s.state === "analysing" || open(s))) return false;
  return Math.max(3000, studies.length * 15);
}

/** POST /studies under the submission's Idempotency-Key. */
export function createStudy(doc: unknown, submission: Submission, client: Client = api): Promise<StudyOut> {
  return submission.send("/studies", doc, async (key) =>
    unwrap(await client.POST("/studies", { body: doc as never, params: { header: { [IDEMPOTENCY_HEADER]: key } } })),
  );
}

export interface CloneArgs {
  id: number;
  changes?: Record<string, unknown>;
  name?: string;
}

/** POST /studies/{id}/clone under the submission's Idempotency-Key. */
export function cloneStudy(args: CloneArgs, submission: Submission, client: Client = api): Promise<StudyOut> {
  const body = { changes: args.changes ?? {}, name: args.name ?? null };
  return submission.send(`/studies/${args.id}/clone`, body, async (key) =>
    unwrap(
      await client.POST("/studies/{study_id}/clone", {
        params: { path: { study_id: args.id }, header: { [IDEMPOTENCY_HEADER]: key } },
        body,
      }),
    ),
  );
}

/** A creating request is safe to send again under its key: retry when no answer came. */
export const retryUnanswered = (count: number, err: unknown) => isNetworkError(err) && count < 5;
export const retryDelay = (n: number) => Math.min(1000 * 2 ** n, 8000);

/** The page's one Submission (kept across renders). */
export function useSubmission(): Submission {
  return useState(() => new Submission())[0];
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
  const submission = useSubmission();
  const clone = useMutation({
    mutationFn: (args: CloneArgs) => cloneStudy(args, submission),
    retry: retryUnanswered,
    retryDelay,
    onSuccess: refresh,
  });
  return { cancel, remove, clone };
}
