// The one small study the client and component tests make against the real API: a
// surrogate backend with a linear y1 and no cost, created under `name`.
import { type StudyOut, type makeClient, unwrap } from "../src/api/client";
import { blankForm, toDocument } from "../src/model/studyForm";

export async function makeSurrogateStudy(api: ReturnType<typeof makeClient>, name: string): Promise<StudyOut> {
  const f = blankForm();
  f.name = name;
  f.backend = "surrogate";
  f.surrogate = JSON.stringify({ models: { y1: { Intercept: 1, A: 0.5 } }, cost_s: 0 });
  return unwrap(await api.POST("/studies", { body: toDocument(f).doc as never }));
}
