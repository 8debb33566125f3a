// The typed client: openapi-fetch over the types generated from the API's /openapi.json
// (schema.d.ts, `npm run gen`). Every request carries the tab's API key; every error
// becomes an ApiError with the API's own {field, message, hint}.
import createClient, { type Middleware } from "openapi-fetch";
import { getKey } from "./auth";
import type { components, paths } from "./schema";

export type Schemas = components["schemas"];
export type StudyOut = Schemas["StudyOut"];
export type RunOut = Schemas["RunOut"];
export type PreviewOut = Schemas["PreviewOut"];
export type AnalysisOut = Schemas["AnalysisOut"];
export type MeasurementOut = Schemas["MeasurementOut"];
export type ScheduleOut = Schemas["ScheduleOut"];
export type CronPreviewOut = Schemas["CronPreviewOut"];
export type DiscrepancyOut = Schemas["DiscrepancyOut"];
export type KeyOut = Schemas["KeyOut"];
export type KeyCreated = Schemas["KeyCreated"];

/** The API's error body, as every 4xx answer carries it. */
export interface ErrorDetail {
  field: string | null;
  message: string;
  hint: string | null;
}

export class ApiError extends Error {
  readonly status: number;
  readonly field: string | null;
  readonly hint: string | null;

  constructor(status: number, detail: ErrorDetail) {
    super(detail.message);
    this.name = "ApiError";
    this.status = status;
    this.field = detail.field;
    this.hint = detail.hint;
  }
}

/** The {field, message, hint} of an error body; a body of another shape is named as such. */
export function errorDetail(status: number, body: unknown): ErrorDetail {
  const detail = (body as { detail?: unknown } | null)?.detail;
  if (detail && typeof detail === "object" && "message" in detail) {
    const d = detail as Record<string, unknown>;
    return {
      field: typeof d.field === "string" ? d.field : null,
      message: String(d.message),
      hint: typeof d.hint === "string" ? d.hint : null,
    };
  }
  if (typeof detail === "string") return { field: null, message: detail, hint: null };
  return { field: null, message: `the API answered ${status}`, hint: null };
}

const withKey: Middleware = {
  onRequest({ request }) {
    const key = getKey();
    if (key) request.headers.set("X-API-Key", key);
    return request;
  },
};

export function makeClient(baseUrl = "", fetchImpl?: typeof fetch) {
  const c = createClient<paths>({ baseUrl, fetch: fetchImpl });
  c.use(withKey);
  return c;
}

export const api = makeClient(typeof window !== "undefined" ? window.location.origin : "");

/** The data of an openapi-fetch answer, or an ApiError thrown with the API's message. */
export function unwrap<T>(res: { data?: T; error?: unknown; response: Response }): T {
  if (res.response.ok) return res.data as T;
  throw new ApiError(res.response.status, errorDetail(res.response.status, res.error));
}

/** fetch with the tab's key, for what the typed client does not cover (files, streams). */
export async function authFetch(path: string, init: RequestInit = {}): Promise<Response> {
  const headers = new Headers(init.headers);
  const key = getKey();
  if (key) headers.set("X-API-Key", key);
  const res = await fetch(path, { ...init, headers });
  if (!res.ok) {
    const body: unknown = await res.json().catch(() => null);
    throw new ApiError(res.status, errorDetail(res.status, body));
  }
  return res;
}

/** Saves a file the API serves behind the key (a link cannot send the header). */
export async function download(path: string, filename: string): Promise<void> {
  const res = await authFetch(path);
  const url = URL.createObjectURL(await res.blob());
  const a = document.createElement("a");
  a.href = url;
  a.download = filename;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}
