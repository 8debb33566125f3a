// The one small study the client and component tests make against the real API: a
// surrogate backend with a linear y1, as a form (`surrogateForm`) or created under `name`
// (`makeSurrogateStudy`).
import { type StudyOut, type makeClient, unwrap } from "../src/api/client";
import { type FormState, blankForm, toDocument } from "../src/model/studyForm";

/** The new-study form of that study; `costS` is each run's simulated cost in seconds. */
export function surrogateForm(name: string, costS = 0): FormState {
  const f = blankForm();
  f.name = name;
  f.backend = "surrogate";
  f.surrogate = JSON.stringify({ models: { y1: { Intercept: 1, A: 0.5 } }, cost_s: costS });
  return f;
}

export async function makeSurrogateStudy(api: ReturnType<typeof makeClient>, name: string): Promise<StudyOut> {
  return unwrap(await api.POST("/studies", { body: toDocument(surrogateForm(name)).doc as never }));
}
