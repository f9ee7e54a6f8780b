"""sootpath from Python: run cases and sweeps, and read their results as tables.

Every function does what the command line's command of the same name does,
in the same library code, and writes the same files (docs/python.md):

    import sootpath
    run = sootpath.run("cases/paper/baseline.toml", set={"particles.count": 5000})
    run.f_c, run.f_c_ci95          # collision frequency, 1/m^3/s, and its 95 % interval
    run.size_distribution          # a pandas DataFrame (or a dict of NumPy arrays)

Tables are pandas DataFrames when pandas can be imported, otherwise dicts
mapping each CSV column name to a NumPy array (int64 for whole numbers,
float64 with NaN for empty cells, object arrays of str for text), in the
CSV's column order. Errors raise :class:`SootpathError` with the message the
command line prints after ``error:``.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from . import _sootpath
from ._sootpath import SootpathError

__all__ = [
    "Run",
    "Story",
    "Sweep",
    "SootpathError",
    "SootpathWarning",
    "read_run",
    "read_sweep",
    "run",
    "sweep",
    "turbulence",
]

__version__: str = _sootpath.VERSION.split(" ")[0]

PathLike = Union[str, "os.PathLike[str]"]
Case = Union[PathLike, Mapping[str, Any]]
Overrides = Union[Mapping[str, Any], Sequence[str], None]
Table = Any  # pandas.DataFrame, or Dict[str, numpy.ndarray] without pandas

_log = logging.getLogger("sootpath")


class SootpathWarning(UserWarning):
    """A run's warning, as the command line prints after ``warning:``."""


def _pandas() -> Any:
    # Looked up at every call, so that a session (or a test) without pandas
    # gets dicts even after pandas was imported once.
    try:
        import pandas
    except ImportError:
        return None
    return pandas


def _table(path: Path) -> Table:
    names, columns = _sootpath.read_table(str(path))
    pd = _pandas()
    if pd is None:
        return dict(zip(names, columns))
    return pd.DataFrame(dict(zip(names, columns)), columns=names)


def _case_args(case: Optional[Case]) -> Tuple[Optional[str], Optional[str]]:
    """(case file, case TOML text): a dict becomes TOML text, a path a file."""
    if case is None:
        return None, None
    if isinstance(case, Mapping):
        return None, _sootpath.to_toml_text(dict(case))
    return os.fspath(case), None


def _interval(v: Any) -> Optional[Tuple[float, float]]:
    return None if v is None else (float(v[0]), float(v[1]))


class Story:
    """The growth story of one particle (``sootpath story --no-trajectories``).

    Attributes:
        particle_id: the particle's id.
        text: the story as ``sootpath story`` prints it.
        merges: one row per particle it absorbed directly (``_story.csv``).
        lineage: every merge of its lineage tree (``_lineage.csv``).
        growth_paths: the run's untouched / grower / absorbed counts
            (``_growth_paths.csv``).
    """

    def __init__(self, particle_id: int, text: str, merges: Table, lineage: Table, growth_paths: Table):
        self.particle_id = particle_id
        self.text = text
        self.merges = merges
        self.lineage = lineage
        self.growth_paths = growth_paths

    def __repr__(self) -> str:
        return f"Story(particle_id={self.particle_id})"

    def __str__(self) -> str:
        return self.text


class Run:
    """A finished run directory: summary.json and its CSV tables.

    ``summary`` is summary.json as a dict; the common numbers have flat
    accessors (counts, frequencies in 1/m^3/s, their 95 % intervals as
    ``(low, high)`` tuples). The tables are read from the directory at each
    access. A run made with ``out=None`` lives in a temporary directory that
    is removed when the ``Run`` is garbage-collected.
    """

    def __init__(self, dir: PathLike, _owner: Optional[tempfile.TemporaryDirectory] = None):
        self.dir = Path(dir)
        self._owner = _owner
        path = self.dir / "summary.json"
        try:
            text = path.read_text()
        except OSError as e:
            raise SootpathError(
                f"cannot read {path}: {e.strerror} (expected a finished run directory written by "
                "`sootpath run` or `sootpath sweep`)"
            ) from None
        try:
            self.summary: Dict[str, Any] = json.loads(text)
        except ValueError as e:
            raise SootpathError(f"{path}: not valid JSON: {e}") from None

    def __repr__(self) -> str:
        return f"Run({str(self.dir)!r}, collisions={self.collisions}, f_c={self.f_c:.4e})"

    def _count(self, key: str) -> int:
        return int(self.summary["counts"][key])

    @property
    def collisions(self) -> int:
        """Collisions over the run."""
        return self._count("collisions")

    @property
    def collisions_ci95(self) -> Tuple[float, float]:
        """The exact Poisson 95 % interval of ``collisions``."""
        return _interval(self.summary["counts"]["collisions_ci95"])  # type: ignore[return-value]

    @property
    def agglomerations(self) -> int:
        """Collisions that merged the pair."""
        return self._count("agglomerations")

    @property
    def friction_collisions(self) -> int:
        """Collisions that sent the pair apart."""
        return self._count("friction_collisions")

    @property
    def f_c(self) -> float:
        """Collision frequency f_c, collisions per m^3 of box per s."""
        return float(self.summary["frequencies"]["f_c_per_m3_s"])

    @property
    def f_c_ci95(self) -> Tuple[float, float]:
        """The 95 % interval of ``f_c``."""
        return _interval(self.summary["frequencies"]["f_c_per_m3_s_ci95"])  # type: ignore[return-value]

    @property
    def f_a(self) -> float:
        """Agglomeration frequency f_a, per m^3 per s."""
        return float(self.summary["frequencies"]["f_a_per_m3_s"])

    @property
    def f_a_ci95(self) -> Tuple[float, float]:
        """The 95 % interval of ``f_a``."""
        return _interval(self.summary["frequencies"]["f_a_per_m3_s_ci95"])  # type: ignore[return-value]

    @property
    def f_a_over_f_c(self) -> Optional[float]:
        """The fraction of collisions that merged; None without a collision."""
        v = self.summary["frequencies"]["f_a_over_f_c"]
        return None if v is None else float(v)

    @property
    def f_a_over_f_c_ci95(self) -> Optional[Tuple[float, float]]:
        """The Wilson 95 % interval of ``f_a_over_f_c``; None without a collision."""
        return _interval(self.summary["frequencies"]["f_a_over_f_c_ci95"])

    @property
    def warnings(self) -> List[str]:
        """The run's warnings (summary.json's ``warnings``)."""
        return list(self.summary.get("warnings", []))

    @property
    def particles(self) -> Table:
        """particles.csv: one row per initial particle (its fate, final state)."""
        return _table(self.dir / "particles.csv")

    @property
    def events(self) -> Table:
        """events.csv: one row per collision (absent with output.write_events = false)."""
        path = self.dir / "events.csv"
        if not path.is_file():
            raise SootpathError(
                f"{self.dir}: no events.csv (the run had output.write_events = false): rerun the case "
                "with set={'output.write_events': True}"
            )
        return _table(path)

    @property
    def timeseries(self) -> Table:
        """timeseries.csv: counts, diameters and rates at every output time."""
        return _table(self.dir / "timeseries.csv")

    @property
    def size_distribution(self) -> Table:
        """size_distribution.csv: the count per diameter bin at every output time."""
        return _table(self.dir / "size_distribution.csv")

    @property
    def lineage(self) -> Table:
        """lineage.csv: every merge of every survivor's lineage tree."""
        return _table(self.dir / "lineage.csv")

    def story(self, particle_id: Optional[int] = None) -> Story:
        """The growth story of ``particle_id`` (default: the largest survivor),
        as ``sootpath story --no-trajectories`` tells it."""
        with tempfile.TemporaryDirectory(prefix="sootpath-story-") as tmp:
            prefix = Path(tmp) / "story"
            text, pid = _sootpath.story(str(self.dir), particle_id, str(prefix))
            tables = [_table(Path(f"{prefix}_{name}.csv")) for name in ("story", "lineage", "growth_paths")]
        return Story(pid, text, *tables)


def _warn(notes: Sequence[str], warned: Sequence[str]) -> None:
    for n in notes:
        _log.info("%s", n)
    for w in warned:
        warnings.warn(w, SootpathWarning, stacklevel=3)


def run(
    case: Case,
    set: Overrides = None,
    out: Optional[PathLike] = None,
    threads: Optional[int] = None,
    seed: Optional[int] = None,
    *,
    force: bool = False,
    progress: bool = False,
) -> Run:
    """Runs a case, as ``sootpath run CASE --out OUT``, and returns its results.

    Args:
        case: a case file (TOML), or the case as a dict of its tables (files it
            names are relative to the working directory).
        set: overrides by dotted key, e.g. ``{"particles.count": 10000}``, or a
            list of ``"KEY=VALUE"`` strings as ``--set`` takes them.
        out: the run directory to write; None: a temporary one, removed with
            the returned ``Run``.
        threads: worker threads (default: every core); results do not depend on it.
        seed: the seed of every random stream (overrides run.seed).
        force: replace a non-empty ``out``.
        progress: show the command line's progress bar on stderr.

    The GIL is released while the case runs; Ctrl-C stops it at the next step
    (nothing is written) and raises KeyboardInterrupt. The run's warnings are
    issued as :class:`SootpathWarning`, its notes logged to the ``sootpath``
    logger. Raises :class:`SootpathError` with the command line's message.
    """
    sets = _sootpath.set_args(set)
    if seed is not None:
        sets.append(f"run.seed={int(seed)}")
    owner = None
    if out is None:
        owner = tempfile.TemporaryDirectory(prefix="sootpath-run-")
        out = Path(owner.name) / "run"
    path, text = _case_args(case)
    if path is None and text is None:
        raise TypeError("case: expected a case file or a dict")
    notes, warned = _sootpath.run(path, text, sets, os.fspath(out), threads, force, progress)
    _warn(notes, warned)
    return Run(out, _owner=owner)


def read_run(dir: PathLike) -> Run:
    """Opens a finished run directory (from ``sootpath run``, ``run`` or
    ``DIR/runs/<name>`` of a sweep)."""
    return Run(dir)


def turbulence(case: Optional[Case] = None, set: Overrides = None) -> Dict[str, Any]:
    """The gas and turbulence a case resolves to, as ``sootpath turbulence --json``:
    a dict with ``gas``, ``turbulence`` (k, epsilon, u', Kolmogorov scales, T_L,
    Re), ``stokes``, ``theory``, ``field``, ``notes`` and ``warnings``.
    Without a case, the paper's baseline."""
    path, text = _case_args(case)
    return json.loads(_sootpath.turbulence(path, text, _sootpath.set_args(set)))


class Sweep:
    """A sweep directory: ``results`` (results.csv, one row per run) and
    ``stats`` (stats.csv, one row per parameter point), read at each access;
    ``run(name)`` opens one case's run directory."""

    def __init__(self, dir: PathLike):
        self.dir = Path(dir)
        if not (self.dir / "results.csv").is_file():
            raise SootpathError(
                f"{self.dir}: not a sweep directory with results: expected {self.dir / 'results.csv'} "
                "(written when `sootpath sweep` ends, or by `sootpath sweep --collect`)"
            )

    def __repr__(self) -> str:
        return f"Sweep({str(self.dir)!r})"

    @property
    def results(self) -> Table:
        """results.csv: one row per run, columns as in the file."""
        return _table(self.dir / "results.csv")

    @property
    def stats(self) -> Table:
        """stats.csv: one row per parameter point (means, spreads, pooled intervals)."""
        return _table(self.dir / "stats.csv")

    def run(self, name: str) -> Run:
        """The run directory of case ``name`` (results.csv's ``name`` column)."""
        return Run(self.dir / "runs" / name)


def sweep(
    sweep: Union[PathLike, Mapping[str, Any]],
    out: PathLike,
    set: Overrides = None,
    replicates: Optional[int] = None,
    threads: Optional[int] = None,
    *,
    force: bool = False,
    progress: bool = False,
) -> Sweep:
    """Runs a parameter sweep, as ``sootpath sweep SWEEP --out OUT``: every case
    into OUT/runs/<name>/, then OUT/results.csv, OUT/stats.csv and the figures.
    Rerunning resumes: finished cases are skipped.

    Args:
        sweep: a sweep file (TOML), or the sweep as a dict; a dict is written to
            ``OUT.sweep.toml`` beside OUT (which the sweep's manifest names),
            with a relative ``base`` taken from the working directory.
        out: the sweep directory.
        set: overrides applied to every case (as ``--set``).
        replicates: replaces the sweep's ``replicates``.
        threads: threads in all, shared between concurrent cases.
        force: write into a directory another sweep made, rerunning changed cases.
        progress: show progress and each case's line on stderr.

    Ctrl-C stops it (finished cases are kept; rerunning resumes) and raises
    KeyboardInterrupt. Points whose numbers are imprecise are warned about as
    :class:`SootpathWarning`.
    """
    out = Path(out)
    if isinstance(sweep, Mapping):
        spec = dict(sweep)
        if "base" in spec and not Path(os.fspath(spec["base"])).is_absolute():
            spec["base"] = str(Path(os.fspath(spec["base"])).absolute())
        path = out.with_name(out.name + ".sweep.toml")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(_sootpath.to_toml_text(spec))
    else:
        path = Path(sweep)
    warned = _sootpath.sweep(
        os.fspath(path), os.fspath(out), _sootpath.set_args(set), replicates, threads, force, progress
    )
    _warn([], warned)
    return Sweep(out)


def read_sweep(dir: PathLike) -> Sweep:
    """Opens a sweep directory that has its tables."""
    return Sweep(dir)
