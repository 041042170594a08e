"""The ``coilpath run`` pipeline: run every study of a scenario and write its outputs.

Interface layer: it calls the studies, then the writers in :mod:`coilpath.io`,
into a staging folder that :func:`coilpath.io.staged_output` publishes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from . import io
from .formation import bench_dragon
from .studies import trajectory

__all__ = ["RunReport", "run_default"]


@dataclass
class RunReport:
    """What a run produced: the summary dict, the files written and headline rows for the terminal."""

    summary: dict = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    headlines: list[tuple[str, str, str]] = field(default_factory=list)  # (quantity, value, reference)


def run_default(out_dir: Path | str, *, step: Callable[[str], None] | None = None) -> RunReport:
    """Run the default scenario (the paper's 223-agent echelon) and publish into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Replaced as a whole once every file has been written.
    step : callable, optional
        Called with a short description before each stage (progress display).
    """
    step = step or (lambda _msg: None)
    report = RunReport()
    formation = bench_dragon()
    names = formation.labels()
    with io.staged_output(out_dir, replace=True) as stage:
        step("trajectory")
        traj = trajectory(formation)
        report.summary["trajectory"] = traj.summary()
        io.write_state_csv(stage / "trajectory.csv", traj.state, names)
        io.write_table_workbook(stage / "result1.xlsx", traj.state, names)
        head = traj.state.xy[:, 0]
        report.headlines.append(
            ("lead (x, y) at 300 s", f"({head[-1, 0]:.6f}, {head[-1, 1]:.6f})", "(4.420274, 2.320429)")
        )
        report.headlines.append(("handle 1 speed at 300 s", f"{traj.state.speed[-1, 1]:.6f} m/s", "0.999709 m/s"))
        io.write_summary(stage / "summary.json", report.summary)
        report.files = sorted(p.name for p in stage.iterdir())
    return report
