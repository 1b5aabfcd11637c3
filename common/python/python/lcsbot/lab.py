"""The study's experiments by name, as ``lcsbot lab list`` and ``lcsbot lab run``."""

from __future__ import annotations

import json
import os
import tempfile
from typing import Any, Dict, List, Mapping, Optional, Union

from lcsbot import _lcsbot


def list() -> List[Dict[str, str]]:  # noqa: A001 - the CLI's verb
    """Every experiment: ``{"name", "system", "description"}``, in the CLI's order."""
    return [
        {"name": n, "system": s, "description": d} for (n, s, d) in _lcsbot.lab_list()
    ]


def run(
    name: str,
    runs: Optional[int] = None,
    set: Optional[Mapping[str, Any]] = None,  # noqa: A002 - the CLI's flag
    out: Optional[Union[str, os.PathLike]] = None,
    threads: Optional[int] = None,
) -> Dict[str, Any]:
    """Runs experiment ``name`` and returns its ``summary.json`` as a dict.

    ``runs`` overrides the preset's number of runs (seeds ``0..runs``); ``set`` maps
    parameter keys to values as ``--set KEY=VALUE`` takes them (``params`` first);
    ``out`` is the run folder to write (per-trial CSV, summary, plots) — without it the
    run goes to a temporary folder that is removed afterwards. An unknown name, key or a
    bad value raises ``ValueError`` naming it.
    """
    if runs is not None and (isinstance(runs, bool) or not isinstance(runs, int) or runs < 1):
        raise ValueError(f"runs = {runs!r}: expected a whole number >= 1")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ValueError(f"threads = {threads!r}: expected a whole number >= 1")
    overrides = dict(set or {})
    if out is None:
        with tempfile.TemporaryDirectory(prefix="lcsbot-lab-") as tmp:
            return json.loads(_lcsbot.lab_run(name, os.path.join(tmp, name), runs, overrides, threads))
    return json.loads(_lcsbot.lab_run(name, os.fspath(out), runs, overrides, threads))


__all__ = ["list", "run"]
