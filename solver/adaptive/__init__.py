"""Surrogate-guided (adaptive) studies: a Gaussian process per response, the next batch by
expected improvement of the overall desirability (or expected hypervolume improvement for a
multi-objective goal), and a stopping rule on the optimum's stability.

``decide(study, observations, spent=..., free=...)`` is the whole loop as one pure function
of the runs made so far, so a service that restarts resumes it from its store.
"""

from solver.adaptive.loop import Decision, Observation, decide, recommend

__all__ = ["Decision", "Observation", "decide", "recommend"]
