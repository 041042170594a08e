"""``coilpath export``: a run's exact motions as files a vehicle or a GIS tool loads (docs/exports.md)."""

# No `from __future__ import annotations` in the command modules: typer reads every command's hints
# with typing.get_type_hints, which compiles each string annotation (~30 ms of every start-up).

import datetime as dt
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from .common import JsonOpt, QuietOpt, app, emit

__all__ = ["export_cmd", "parse_origin"]


def parse_origin(text: str) -> tuple[float, float, float | None]:
    """``LAT,LON`` or ``LAT,LON,ALT`` (deg, deg, m) of ``--origin``; the ranges are checked by the frame.

    Examples
    --------
    >>> parse_origin("47.3977,8.5456,488"), parse_origin(" -33.9, 151.2 ")
    ((47.3977, 8.5456, 488.0), (-33.9, 151.2, None))
    """
    parts = [p.strip() for p in text.split(",")]
    try:
        if len(parts) not in (2, 3):
            raise ValueError
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError("--origin", "LAT,LON or LAT,LON,ALT (deg, deg, m), e.g. 47.3977,8.5456,488", text) from None
    return values[0], values[1], values[2] if len(values) == 3 else None


def _epoch(text: str) -> dt.datetime:
    try:
        when = dt.datetime.fromisoformat(text)
    except ValueError:
        when = None
    if when is None or when.tzinfo is None:
        raise InputError("--epoch", "an ISO 8601 date-time with a time zone, e.g. 2026-05-01T10:00:00Z", text)
    return when


@app.command("export")
def export_cmd(
    results: Annotated[Path, typer.Argument(help="A results folder of `coilpath run` with outputs.export set.")],
    formats: Annotated[
        list[str],
        typer.Option("--format", "-f", help="csv, parquet, geojson, kml or mission (repeat for several)."),
    ],
    handles: Annotated[
        bool, typer.Option("--handles/--agents", help="Every handle, or every agent's centre (default).")
    ] = False,
    origin: Annotated[
        str | None,
        typer.Option(help="Geodetic origin LAT,LON[,ALT] (deg, deg, m on WGS84); default the run's geodetic table."),
    ] = None,
    rotation: Annotated[
        float | None, typer.Option(help="Local x axis from east, counter-clockwise (deg); default the run's or 0.")
    ] = None,
    epoch: Annotated[
        str | None, typer.Option(help="The instant of t = 0 s (ISO 8601 with zone); default the run's.")
    ] = None,
    out_dir: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder (default: RESULTS-export).")
    ] = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Write the motions a run kept (trajectory, turnaround) as per-agent tables, GeoJSON, KML tracks or missions."""
    from ..export import GeoFrame, export_results, read_results
    from ..output import check_output

    dest = out_dir if out_dir is not None else results.with_name(f"{results.name}-export")
    target = check_output(dest)  # refuse a folder that is not coilpath's before any work
    frame = None
    if origin is not None or rotation is not None or epoch is not None:
        _, run_frame = read_results(results)  # the flags override the run's frame field by field
        base = {} if run_frame is None else {**run_frame.origin(), "epoch": run_frame.epoch}
        if origin is not None:
            lat, lon, alt = parse_origin(origin)
            base |= {"lat_deg": lat, "lon_deg": lon} | ({} if alt is None else {"alt_m": alt})
        elif run_frame is None:
            raise InputError("--origin", "LAT,LON[,ALT]: the run has no [geodetic] origin to turn or time", None)
        if rotation is not None:
            base["rotation_deg"] = rotation
        if epoch is not None:
            base["epoch"] = _epoch(epoch)
        frame = _frame(GeoFrame, base)
    files = export_results(results, target, formats, of="handles" if handles else "agents", frame=frame)
    summary = {"export": {"formats": list(formats), "of": "handles" if handles else "agents", "files": len(files)}}
    emit(summary, as_json, quiet, f"wrote {len(files)} files to {dest}/")


def _frame(cls, fields: dict):
    """The frame of ``fields``, its errors naming the flags."""
    try:
        return cls(**fields)
    except InputError as e:
        flag = {"lat_deg": "--origin", "lon_deg": "--origin", "alt_m": "--origin", "rotation_deg": "--rotation"}
        raise InputError(flag.get(e.field, e.field), e.allowed, e.value) from None
