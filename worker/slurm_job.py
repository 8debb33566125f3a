"""The inside of a Slurm job (worker/slurm.py): run one design point in its run directory.

``python -m worker.slurm_job RUN_DIR`` reads the study document and the point (and an
investigation's run's variant) that the worker wrote there, builds the study's backend and
runs the point, writing the same result or error files as the local executor's child
(worker/procgroup.py), which the worker reads once the job has ended.
The backend's MPI ranks come from the job's allocation.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from solver.discrepancy.variant import point_backend
from solver.study import study_from_mapping
from worker import procgroup
from worker.slurm import JOB_INPUT


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        sys.stderr.write("usage: python -m worker.slurm_job RUN_DIR\n")
        return 2
    run_dir = Path(argv[0])
    data = json.loads((run_dir / JOB_INPUT).read_text())
    point = {str(k): float(v) for k, v in data["point"].items()}

    def job(directory: Path) -> dict[str, float]:
        # a discrepancy investigation's run carries its effects and seed
        backend = point_backend(study_from_mapping(data["document"]), data.get("variant"))
        return backend.run(point, directory, None)

    return procgroup._child_main(job, run_dir)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
