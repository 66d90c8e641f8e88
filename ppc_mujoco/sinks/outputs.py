"""The outputs of one run, chosen in one place for the command line (``run``, ``baseline``)
and the API (``ppc_mujoco.run``): an MCAP file, a Rerun file and live Rerun viewers."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Optional

from ..simulation.engine import Sink
from .mcap import McapSink

__all__ = ["run_sinks"]


def run_sinks(folder: Optional[Path], stem: str, *, mcap: bool = True, rrd: bool = True,
              live: Sequence[str] = ()) -> tuple[list[Sink], list[Path]]:
    """The sinks of a run and the files they write: ``folder/stem.mcap`` (``mcap``) and
    ``folder/stem.rrd`` (``rrd``), none without a ``folder``; one Rerun sink writes the
    ``.rrd`` and streams to the ``live`` viewers (gRPC URLs) together."""
    sinks: list[Sink] = []
    paths: list[Path] = []
    if folder is not None and mcap:
        paths.append(folder / f"{stem}.mcap")
        sinks.append(McapSink(paths[-1]))
    rrd_path = folder / f"{stem}.rrd" if folder is not None and rrd else None
    if rrd_path is not None:
        paths.append(rrd_path)
    if rrd_path is not None or live:
        # imported here for start-up only: Rerun's import (about 0.3 s) when a run writes an .rrd or streams
        from .rerun import RerunSink  # noqa: PLC0415

        sinks.append(RerunSink(rrd_path, live=live))
    return sinks, paths
