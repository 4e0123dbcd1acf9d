"""What a problem draws its figures with (``Problem.figures``: the results table, the run
directory for the arrays stored beside the rows, an output directory -> ``[(title, path)]``):
matplotlib without a display, the backends' colours, a row's stored arrays, and a disk
cache of figures drawn from unchanged inputs."""

from __future__ import annotations

import pickle
import re
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from ocsuite import cache

#: tab20 and tab20b, saturated shades first: 40 colours, written out so that no matplotlib
#: release can change them. The bundled backends own the first ``SPARE_FROM`` entries (each
#: declares its own, :attr:`ocsuite.backend.Backend.colour`); the rest are for the others.
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
           "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#6b6ecf", "#b5cf6b", "#e7ba52", "#d6616b", "#ce6dbd",
           "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94", "#f7b6d2", "#c7c7c7", "#dbdb8d", "#9edae5",
           "#5254a3", "#8ca252", "#bd9e39", "#ad494a", "#a55194", "#9c9ede", "#cedb9c", "#e7cb94", "#e7969c", "#de9ed6")
SPARE_FROM = 32


def backend_colour(name: str) -> str:
    """The colour of a backend in every figure of every report: the one its
    :class:`~ocsuite.backend.Backend` declares (``colour``, each bundled backend a fixed
    entry of :data:`PALETTE`), or for a backend that declares none one of the entries no
    bundled backend uses, chosen by a hash of its name (two such backends may share one)."""
    from ocsuite import registry

    backend = registry.backends().get(name)
    if backend is not None and backend.colour:
        return backend.colour
    spare = PALETTE[SPARE_FROM:]
    return spare[int(cache.digest(name)[:8], 16) % len(spare)]


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "ocsuite"
    return plt


def save(plt, fig, path: Path) -> None:
    """Lay out, write without the (version-dependent) Software stamp, close."""
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


def frame_digest(frame: pd.DataFrame) -> str:
    """A hash of a table's columns, types and values."""
    try:
        values = pd.util.hash_pandas_object(frame, index=False).to_numpy().tobytes()
    except TypeError:  # cells pandas cannot hash (lists): their text
        values = frame.to_csv(index=False).encode()
    return cache.digest(list(frame.columns), [str(t) for t in frame.dtypes], values)


def file_digest(path: Path) -> str:
    path = Path(path)
    return cache.digest(path.read_bytes()) if path.is_file() else "-"


def cached_figures(name: str, inputs: tuple, draw: Callable[[], list[tuple[str, Path]]],
                   out_dir: Path) -> list[tuple[str, Path]]:
    """``draw()``'s figures, or the PNGs it drew before from the same inputs, written into
    ``out_dir``. ``inputs`` must hold everything the drawing reads (hashes of its data);
    this module's code, the plotting library's version and ``name`` complete the key
    (its version from the installed metadata: a cached figure needs no matplotlib import)."""
    from ocsuite.registry import installed_version

    key = cache.digest(name, inputs, installed_version("matplotlib"), cache.source_hash(Path(__file__)))
    data = cache.load("figures", key)
    if data is not None:
        try:
            stored = pickle.loads(data)
        except Exception:
            stored = None
        if stored is not None:
            out = []
            for title, file_name, png in stored:
                path = Path(out_dir) / file_name
                if not (path.is_file() and path.read_bytes() == png):
                    path.write_bytes(png)
                out.append((title, path))
            return out
    figures = draw()
    cache.store("figures", key, pickle.dumps([(title, path.name, path.read_bytes()) for title, path in figures]))
    return figures


def load_artifacts(run_dir: Path, row) -> dict | None:
    if not isinstance(row.get("artifact"), str):
        return None
    path = Path(run_dir) / row["artifact"]
    if not path.is_file():
        return None
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def pick_row(frame: pd.DataFrame, instance: str, formulation: str, smoother: str = "none"):
    """The verified row of the first backend (by name) for this instance and formulation."""
    rows = frame[(frame.instance == instance) & (frame.formulation == formulation)
                 & (frame.smoother == smoother) & frame.verified & frame["artifact"].notna()]
    if rows.empty:
        return None
    return rows.sort_values(["backend", "settings", "repeat"]).iloc[0]


def safe_name(name: str) -> str:
    """An instance name as a file name: every character but letters, digits, '.', '-' -> '_'."""
    return re.sub(r"[^A-Za-z0-9.-]", "_", name)
