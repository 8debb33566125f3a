"""How one run is split over MPI ranks: the one place that chooses grid, ghost cutoff and
launcher.

The chopper's chamber is long in x (feed direction), tall in z and, at study fidelity,
2.4 m wide in y, the rotor's axis. Straw arrives spread over the width and the rotor turns
about y, so slabs across the width (``processors 1 N 1``) hold equal shares of straw and of
rotor mesh, whereas an x or z split puts the rotor on some ranks and the empty field on
others. LIGGGHTS-PUBLIC 3.8 has no ``balance`` or ``fix balance`` command (they came with
later LAMMPS and LIGGGHTS-PREMIUM); the even split along the width is the load balance it
offers, and for a uniform feed it is the balanced one.

A bond whose partner sits on another rank must find it as a ghost, so the ghost cutoff of
an MPI deck covers the longest intact bond (``r0 + sigma_max / kn``, twice for safety, as in
docs/liggghts-build.md) as well as the granular pair cutoff. A slab narrower than that
cutoff would ghost its neighbours' neighbours; the run is refused before it starts.
"""

from __future__ import annotations

import os
import shlex
import time
from dataclasses import dataclass

from solver.dem.deckfmt import g
from solver.dem.model.fidelity import fidelity
from solver.dem.model.plan import RunPlan
from solver.dem.model.spec import RunSpec
from solver.errors import InputError

MPIRUN_ENV = "DEMDOE_MPIRUN"
"""The MPI launcher command (default ``mpirun``); e.g. ``srun --mpi=pmix`` under Slurm."""
DEFAULT_MPIRUN = "mpirun"
# Several runs may share a node: OpenMPI's default binding (ranks to cores 0..N-1) would
# pile every run onto the same cores, so ranks float and the kernel spreads them.
_MPIRUN_FLAGS = ("--bind-to", "none")
YIELD_ENV = "DEMDOE_MPI_YIELD"
"""Whether a rank waiting for a message gives its CPU away (OpenMPI's
``mpi_yield_when_idle``): ``auto`` (the default, see :func:`yield_when_idle`), ``on`` or
``off``. An ``OMPI_MCA_mpi_yield_when_idle`` in the environment is left to decide."""
_YIELD_MODES = {"auto": None, "on": True, "1": True, "true": True,
                "off": False, "0": False, "false": False}
_LOADAVG = "/proc/loadavg"


@dataclass(frozen=True)
class Decomposition:
    """The ranks of one run and the deck lines and launcher they need."""

    ranks: int
    grid: tuple[int, int, int]
    ghost_cutoff_m: float
    slab_width_m: float

    @property
    def flavour(self) -> str | None:
        """Which LIGGGHTS build runs it (solver/dem/binary.py): the MPI one for several
        ranks, else the install's default (an MPI-only install runs one rank as well)."""
        return "mpi" if self.ranks > 1 else None

    def deck_lines(self) -> list[str]:
        """``processors`` and ``communicate`` for the deck header (before read_data)."""
        if self.ranks == 1:
            return ["communicate     single vel yes"]
        gx, gy, gz = self.grid
        return [
            f"processors      {gx} {gy} {gz}",
            f"communicate     single cutoff {g(self.ghost_cutoff_m)} vel yes",
        ]

    def launcher(self) -> list[str]:
        """The command prefix that starts the ranks; empty for one rank (serial build)."""
        if self.ranks == 1:
            return []
        words = shlex.split(os.environ.get(MPIRUN_ENV) or DEFAULT_MPIRUN)
        if os.path.basename(words[0]) != "mpirun":
            return [*words, "-n", str(self.ranks)]
        extra = ["--allow-run-as-root"] if os.geteuid() == 0 else []
        if "OMPI_MCA_mpi_yield_when_idle" not in os.environ and yield_when_idle(self.ranks):
            extra += ["--mca", "mpi_yield_when_idle", "1"]
        return [*words, "-np", str(self.ranks), *_MPIRUN_FLAGS, *extra]

    def summary(self) -> dict[str, object]:
        return {"ranks": self.ranks, "grid": list(self.grid),
                "ghost_cutoff_m": self.ghost_cutoff_m, "slab_width_m": self.slab_width_m}


def yield_when_idle(ranks: int) -> bool:
    """Whether the ranks of a run about to start should yield their CPU while they wait.

    OpenMPI's ranks poll for messages, busily, unless the node is oversubscribed by MPI's own
    count (more ranks than slots). Other work on the node is not in that count: two pytest
    workers or two Celery runs on one machine. A polling rank then spends its time slices
    spinning while the rank it waits for has no CPU, and each step waits for the slowest
    rank: a 2-rank smoke run beside one busy process took 51.5 s polling and 6.5 s yielding
    (3.0 s on the quiet machine; docs/cluster.md, "Ranks that share their cores"). On a
    machine of its own a yielding rank is somewhat slower, so ``auto`` yields only when the
    ranks and the processes runnable right now (other than this one) outnumber the CPUs this
    process may use. Raises InputError (field ``DEMDOE_MPI_YIELD``) for a value it does not
    know.
    """
    mode = (os.environ.get(YIELD_ENV) or "auto").strip().lower()
    if mode not in _YIELD_MODES:
        raise InputError(f"{YIELD_ENV}={mode!r} is not one of auto, on, off", field=YIELD_ENV,
                         hint="unset it for auto, or set on or off")
    forced = _YIELD_MODES[mode]
    if forced is not None:
        return forced
    return ranks + runnable_elsewhere() > local_slots()


def runnable_elsewhere(samples: int = 5, interval_s: float = 0.02) -> int:
    """Processes runnable on this machine now, other than the caller: the median over a few
    readings of the kernel's count of runnable tasks (``/proc/loadavg``, fourth field), less
    the caller itself. The load averages would lag a minute behind (a serial run that just
    ended would still count); a snapshot sees the work that competes with the ranks. 0
    where the kernel does not say."""
    counts = []
    for i in range(samples):
        try:
            with open(_LOADAVG) as f:
                counts.append(int(f.read().split()[3].split("/")[0]))
        except (OSError, IndexError, ValueError):
            return 0
        if i + 1 < samples:
            time.sleep(interval_s)
    counts.sort()
    return max(0, counts[len(counts) // 2] - 1)


def requested_ranks(spec: RunSpec, *, here: bool = True) -> int:
    """The spec's ``cores``, else its fidelity preset's.

    A preset's default is for a cluster job (the study preset asks 32); a run made ``here``
    takes at most the slots this machine or its Slurm allocation gives, so the same
    document runs on a laptop instead of failing in ``mpirun``. The cores a spec names are
    kept as asked. The submitting side of a cluster job asks with ``here=False``.
    """
    if spec.cores is not None:
        return spec.cores
    wanted = fidelity(spec.fidelity).cores
    return min(wanted, local_slots()) if here else wanted


def local_slots() -> int:
    """The ranks a run started here may take: the Slurm allocation's tasks inside a job,
    else the CPUs this process may run on."""
    tasks = os.environ.get("SLURM_NTASKS", "")
    if tasks.isdigit() and int(tasks) > 0:
        return int(tasks)
    return max(1, len(os.sched_getaffinity(0)))


def ghost_cutoff_m(plan: RunPlan) -> float:
    """The ghost cutoff an MPI deck needs: the pair cutoff plus skin, or twice the longest
    intact bond, whichever is longer."""
    chain = plan.chain
    pair = 2.0 * chain.contact_radius + plan.fidelity.neighbor_skin_m
    bond = 2.0 * (chain.spacing + chain.bond.normal_strength / chain.bond.normal_stiffness)
    return max(pair, bond)


def max_ranks(plan: RunPlan) -> int:
    """The most slabs the chamber's width can be cut into, each at least a ghost cutoff."""
    return max(1, int(plan.geometry.width_m / ghost_cutoff_m(plan)))


def decompose(plan: RunPlan, ranks: int | None = None) -> Decomposition:
    """Slabs across the width for ``ranks`` (default: the spec's or the preset's cores).

    Raises InputError (field ``cores``) when the width cannot be cut that finely.
    """
    n = requested_ranks(plan.spec) if ranks is None else ranks
    if n < 1:
        raise InputError(f"cores must be at least 1, got {n}", field="cores")
    cutoff = ghost_cutoff_m(plan)
    most = max_ranks(plan)
    if n > most:
        raise InputError(
            f"{n} ranks cannot split the {g(plan.geometry.width_m)} m wide chamber: each "
            f"slab must be at least the ghost cutoff {g(cutoff * 1000)} mm wide, so at most "
            f"{most} ranks",
            field="cores", hint=f"ask for at most {most} cores, or a wider chamber")
    return Decomposition(ranks=n, grid=(1, n, 1), ghost_cutoff_m=cutoff,
                         slab_width_m=plan.geometry.width_m / n)
