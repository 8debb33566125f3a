"""A few plots of one run (matplotlib, Agg: no display on a worker)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from solver.dem.post.responses import Series


def write_plots(out: Path, series: Series, responses: dict[str, Any]) -> list[str]:
    """torque_power.png, kinetic_energy.png, fragment_lengths.png, sampling_areas.png."""
    out.mkdir(parents=True, exist_ok=True)
    written: list[str] = []

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(series.t, series.torque, lw=0.8, label="torque M (N m)")
    ax2 = ax.twinx()
    ax2.plot(series.t, series.power, lw=0.8, color="tab:red", alpha=0.6, label="power (W)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("M (N m)")
    ax2.set_ylabel("P = M omega (W)")
    ax.set_title("drive torque and power")
    fig.tight_layout()
    fig.savefig(out / "torque_power.png", dpi=110)
    plt.close(fig)
    written.append("torque_power.png")

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(series.e_t, series.ke_trans, label="translational")
    ax.plot(series.e_t, series.ke_rot, label="rotational")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("straw kinetic energy (J)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "kinetic_energy.png", dpi=110)
    plt.close(fig)
    written.append("kinetic_energy.png")

    hist = responses["fragment_length_histogram"]
    edges = hist["edges_mm"]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.bar(edges, [100 * v for v in hist["mass_fraction"]], width=18, align="edge")
    ax.set_xlabel("fragment length (mm), bin start")
    ax.set_ylabel("mass (%)")
    ax.set_title(f"chopping rate {responses['chopping_rate_pct'] or 0:.1f} % "
                 f"({responses.get('chopping_rate_basis', 'entered')})")
    fig.tight_layout()
    fig.savefig(out / "fragment_lengths.png", dpi=110)
    plt.close(fig)
    written.append("fragment_lengths.png")

    areas = responses.get("sampling_area_mass_kg")
    if areas:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.bar(range(1, len(areas) + 1), [1000 * a for a in areas])
        ax.set_xlabel("sampling area along the pass")
        ax.set_ylabel("thrown mass (g)")
        cv = responses.get("throwing_cv_pct")
        ax.set_title(f"throwing CV {cv:.1f} %" if cv is not None else "throwing CV n/a")
        fig.tight_layout()
        fig.savefig(out / "sampling_areas.png", dpi=110)
        plt.close(fig)
        written.append("sampling_areas.png")
    return written
