"""bondlab from Python: contact models, single-contact protocols, one contact stepped by hand,
and whole scenes (specimen genesis, bonding, lab tests).

Everything runs in the bondlab Rust libraries, linked into this package (not the command line).
Conventions are bondlab's: SI units, contact frame ``(n, t1, t2)``, motion of end 2 relative to
end 1 (opening positive), forces and moments on end 1, **tension positive** (compression is a
negative normal force or stress). Column names and units of every history are those of the CSV
files the command line writes (:func:`columns`).

Quick start::

    import bondlab
    sb = bondlab.Model("softbond", sb_ten=20e6)
    r = bondlab.protocol("pull", model=sb)
    r.history["normal_stress"].max()       # Pa, tension positive
    r.summary[0]["peak_tension"]["stress"]  # the same peak, from every step

A history is a :class:`pandas.DataFrame` when pandas is installed, else a ``dict`` of NumPy
arrays (strings for ``contact``, ``bond_status`` and ``events``; NaN where the CSV cell is
empty, e.g. a stress on a model without area). Numbers are bit-identical to the CSV's.
"""

from __future__ import annotations

import csv as _csv
import json as _json
import math as _math
import os as _os
import sys as _sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path as _Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as _np

from . import _native

History = Any
"""A history table: a pandas DataFrame when pandas is installed (its ``attrs["units"]`` is
:func:`columns`), else ``Dict[str, numpy.ndarray]`` (float64 for numbers, NaN for empty CSV
cells; object arrays of str for ``contact``, ``bond_status``, ``events``; int64 for ``step``)."""

PropertyValue = Union[float, int, bool, Sequence[float], Sequence[Sequence[float]]]
"""A property value: a number (or bool), ``[x, y, z]`` (contact-frame components) or
``[[m, d], ...]``."""

__all__ = [
    "Model",
    "models",
    "protocols",
    "columns",
    "protocol",
    "ProtocolResult",
    "Contact",
    "run",
    "SceneResult",
    "BlockSceneResult",
    "Interrupted",
    "read_csv",
]

__version__ = "0.1.0"

try:  # pandas is optional: histories are DataFrames when it is there.
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

_TEXT_COLUMNS = ("contact", "bond_status", "events")


def _frame(columns: Dict[str, Any], as_dict: bool = False) -> History:
    """A dict of arrays, or a DataFrame of it when pandas is installed (and not ``as_dict``)."""
    if _pd is None or as_dict:
        return columns
    return _pd.DataFrame(columns)


def _table(native: Dict[str, Any], as_dict: bool = False) -> History:
    cols: Dict[str, Any] = {}
    for name, unit in _native.column_units():
        v = native[name]
        if name in _TEXT_COLUMNS:
            cols[name] = _np.array(v, dtype=object)
        else:
            cols[name] = _np.frombuffer(v, dtype=_np.float64).copy()
    cols["step"] = cols["step"].astype(_np.int64)
    t = _frame(cols, as_dict)
    if _pd is not None and not as_dict:
        t.attrs["units"] = columns()  # {column: SI unit}, as the CSV's
    return t


def columns() -> Dict[str, str]:
    """``{column name: SI unit}`` of every history column, in CSV order (``-``: a pure
    number or text)."""
    return dict(_native.column_units())


# ---------------------------------------------------------------------------------------------
# Models


def models() -> List[Dict[str, Any]]:
    """The catalogue of built-in contact models, as ``bondlab models`` prints it.

    Each entry: ``name``, ``description`` and ``properties``, a list of dicts with ``name``,
    ``unit`` (SI), ``default`` (text), ``range`` (text, e.g. ``[0, inf)``), ``access``
    (``rw`` or ``ro``) and ``description``.
    """
    return _json.loads(_native.catalog_json())


class Model:
    """A contact model by name with property overrides, checked on construction.

    ``Model("softbond", sb_ten=20e6, sb_coh=100e6)``: every keyword is a property of the
    model (see :func:`models` for names, units and ranges); a value is a number (or bool),
    ``[x, y, z]`` or ``[[m, d], ...]``. The overrides are applied to the model's defaults in
    the order given and the result validated: an unknown model or property, or a value out of
    range, raises :class:`ValueError` with the message of the command line's
    ``--set name=value``.

    Given to :func:`protocol`, the overrides apply after the protocol's own defaults, as
    ``bondlab protocol NAME --model M --set ...`` does. Given to :class:`Contact`, they apply
    to the model's defaults.
    """

    def __init__(self, name: str, **properties: PropertyValue) -> None:
        self.name = name
        self.overrides: List[Tuple[str, PropertyValue]] = list(properties.items())
        self._values = _json.loads(_native.check_model(name, self.overrides))

    @property
    def values(self) -> Dict[str, PropertyValue]:
        """The read-write property values of the checked model (defaults and overrides), in
        the units of :func:`models`."""
        return dict(self._values)

    def with_(self, **properties: PropertyValue) -> "Model":
        """The same model with more overrides (checked again)."""
        return Model(self.name, **dict(self.overrides), **properties)

    def __repr__(self) -> str:
        args = "".join(f", {k}={v!r}" for k, v in self.overrides)
        return f"Model({self.name!r}{args})"


def _model(model: Union[None, str, Model], name: str) -> Tuple[str, List[Tuple[str, Any]]]:
    if model is None:
        return _native.default_model(name), []
    if isinstance(model, str):
        return model, []
    if isinstance(model, Model):
        return model.name, model.overrides
    raise TypeError(f"model: expected a model name or bondlab.Model, got {type(model).__name__}")


# ---------------------------------------------------------------------------------------------
# Protocols


def protocols() -> Dict[str, str]:
    """``{name: one-line description}`` of the named single-contact protocols."""
    return dict(_native.protocol_names())


@dataclass
class ProtocolResult:
    """What :func:`protocol` returns.

    * ``history``: the long table, one row per contact per record, columns and units as the
      CSV (:func:`columns`); a DataFrame with pandas, else a dict of NumPy arrays.
    * ``summary``: one dict per contact: ``peak_tension`` / ``peak_compression`` (each
      ``{force (N), stress (Pa or None), step, normal_displacement (m)}`` or None, checked
      every step, not only at records), ``peak_shear_force`` (N), ``failure_mode``,
      ``opening_at_breakage`` (m), ``breakage_step``, ``dissipated`` (``{mechanism: J}``),
      ``total_dissipated``, ``strain_energy`` and ``work`` (J, final), ``final_status``,
      ``final_normal_force`` / ``final_shear_force`` (N), ``final_active``.
    * ``checks``: the closed-form checks (``name, expected, measured, deviation, tolerance,
      passed``), empty when the protocol has none for this model; ``passed``: all of them.
    * ``files``: what was written (empty without ``out``); ``text``: the report as printed.
    """

    name: str
    model: str
    history: History
    summary: List[Dict[str, Any]]
    checks: List[Dict[str, Any]]
    files: List[str]
    text: str

    @property
    def passed(self) -> bool:
        """All closed-form checks passed (True when there are none)."""
        return all(c["passed"] for c in self.checks)

    def contact(self, label: str) -> History:
        """The rows of one contact (all contacts of a single-contact protocol)."""
        h = self.history
        if _pd is not None and isinstance(h, _pd.DataFrame):
            return h[h["contact"] == label].reset_index(drop=True)
        mask = h["contact"] == label
        return {k: v[mask] for k, v in h.items()}


def _protocol_result(d: Dict[str, Any], as_dict: bool) -> ProtocolResult:
    return ProtocolResult(
        name=d["name"],
        model=d["model"],
        history=_table(d["table"], as_dict),
        summary=_json.loads(d["summaries"]),
        checks=_json.loads(d["checks"]),
        files=list(d["files"]),
        text=d["text"],
    )


def protocol(
    name: Union[str, _os.PathLike],
    model: Union[None, str, Model] = None,
    out: Union[None, str, _os.PathLike] = None,
    *,
    as_dict: bool = False,
) -> ProtocolResult:
    """Runs a single-contact protocol and returns its history and summary.

    ``name`` is one of :func:`protocols` (``pull``, ``shear``, ``bend``, ``sn-tension``, ...),
    or a protocol written in TOML: a path to a ``.toml`` file, or the TOML text itself (any
    string with a newline); a TOML protocol names its own model (key ``model``), so ``model``
    must be None then. For a named protocol, ``model`` is a name or a :class:`Model`
    (default: ``springnetwork`` for the ``sn-*`` protocols, else ``linear``).

    With ``out``, writes the files ``bondlab protocol ... --out OUT`` writes (CSV, SVG). The
    GIL is released while the protocol runs. Bad input raises :class:`ValueError` with the
    command line's message. ``as_dict=True`` gives the history as a dict of arrays even
    with pandas installed.
    """
    out_s = None if out is None else _os.fspath(out)
    text = None
    if isinstance(name, _os.PathLike) or (isinstance(name, str) and "\n" not in name and name.endswith(".toml")):
        path = _os.fspath(name)
    elif isinstance(name, str) and "\n" in name:
        path, text = "protocol", name
    else:
        m, sets = _model(model, name)
        return _protocol_result(_native.run_protocol(name, m, sets, out_s), as_dict)
    if model is not None:
        raise ValueError(
            "model: a TOML protocol names its model with its `model` key; leave model=None"
        )
    return _protocol_result(_native.run_protocol_file(path, text, out_s), as_dict)


# ---------------------------------------------------------------------------------------------
# One contact by hand


def _methods_json(methods: Sequence[Union[str, Dict[str, Any]]]) -> str:
    entries = []
    for m in methods:
        if isinstance(m, str):  # "bond" / "unbond" with the default gap interval
            entries.append({m: {}})
        else:
            entries.append(m)
    return _json.dumps(entries)


class Contact:
    """One contact of any built-in model, stepped from Python under imposed relative motion.

    ``Contact(model, r1=1.25e-3, r2=1.25e-3)`` (two balls, m), ``Contact(model, r=...)`` (a
    ball on a wall), or ``Contact(model, area=..., length=...)`` (two faces, m² and m);
    ``gap`` is the initial surface gap (m, negative = overlap); ``methods`` are applied in
    order on the fresh contact before the first step, as the ``[[methods]]`` of a TOML
    protocol: ``{"deformability": {"emod": 1e8, "kratio": 2.5}}``,
    ``{"compute-stiffness": {"emod": ..., "poisson": ...}}``,
    ``{"assign-stiffness": {"kn": ..., "kratio": ...}}``, ``"bond"`` or
    ``{"bond": {"gap_low": ..., "gap_high": ...}}``, ``"unbond"``. ``dt`` (s) is the fixed
    timestep, ``inertial_mass`` (kg) is used by dashpots only; ``elastic_only`` suspends
    every non-linear limit.

    Each step is one of the harness driver (its ``Stepper``, the step that protocols run):
    ``du = velocity·dt``, ``dθ = spin·dt`` (contact frame, end 2 relative to end 1:
    ``velocity[0] > 0`` opens, ``[1]``, ``[2]`` shear along t1, t2; ``spin[0]`` twists,
    ``[1]``, ``[2]`` bend), the gap is updated first, then the law is stepped; work is
    accumulated by the trapezoidal rule. The same motion as a TOML protocol gives the same
    numbers, bit for bit.
    """

    def __init__(
        self,
        model: Union[str, Model],
        *,
        r1: Optional[float] = None,
        r2: Optional[float] = None,
        r: Optional[float] = None,
        area: Optional[float] = None,
        length: Optional[float] = None,
        gap: float = 0.0,
        methods: Sequence[Union[str, Dict[str, Any]]] = (),
        dt: float = 1e-6,
        inertial_mass: float = 1.0,
        elastic_only: bool = False,
        label: str = "c1",
        as_dict: bool = False,
    ) -> None:
        name, sets = _model(model, "")
        if r is not None:
            geometry = [r]
        elif area is not None or length is not None:
            geometry = [area, length, 0.0]
        else:
            geometry = [1.25e-3 if r1 is None else r1, 1.25e-3 if r2 is None else r2]
        if any(g is None for g in geometry):
            raise ValueError("geometry: give r1 and r2, or r, or area and length")
        self._c = _native.NativeContact(
            name, sets, [float(g) for g in geometry], float(gap), _methods_json(methods),
            float(dt), float(inertial_mass), bool(elastic_only), label,
        )
        self.dt = float(dt)
        self._as_dict = as_dict

    @property
    def model(self) -> str:
        """The model name."""
        return self._c.model

    @property
    def steps(self) -> int:
        """Steps taken so far."""
        return self._c.steps

    def move(
        self,
        steps: int,
        velocity: Sequence[float] = (0.0, 0.0, 0.0),
        spin: Sequence[float] = (0.0, 0.0, 0.0),
        record_every: int = 1,
    ) -> History:
        """Steps ``steps`` times at constant ``velocity`` (m/s) and ``spin`` (rad/s), in one
        call into Rust (the GIL released); returns the records taken every ``record_every``
        steps and at the last step, as a history table (CSV columns)."""
        t = self._c.drive(
            [float(x) for x in velocity], [float(x) for x in spin], int(steps), int(record_every)
        )
        return _table(t, self._as_dict)

    def step(self, du: Sequence[float] = (0.0, 0.0, 0.0), dtheta: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """One step with the increments ``du`` (m) and ``dtheta`` (rad), contact frame."""
        self._c.step([float(x) for x in du], [float(x) for x in dtheta])

    def record(self) -> Dict[str, Any]:
        """The current state as one record: ``{column: value}`` (CSV columns; ``events``
        gathers the events since the previous record)."""
        t = _table(self._c.record(), as_dict=True)
        return {k: (v[0].item() if hasattr(v[0], "item") else v[0]) for k, v in t.items()}


# ---------------------------------------------------------------------------------------------
# Scenes


def read_csv(path: Union[str, _os.PathLike], as_dict: bool = False) -> History:
    """Reads a bondlab CSV (a scene's or lab run's ``history.csv``, a protocol CSV) exactly:
    numbers with Python's correctly rounded ``float`` (bondlab writes shortest round-trip
    text), empty cells as NaN, text columns as strings."""
    with open(path, newline="") as f:
        rows = list(_csv.reader(f))
    if not rows:
        return _frame({}, as_dict)
    header, body = rows[0], rows[1:]
    cols: Dict[str, Any] = {}
    for j, name in enumerate(header):
        cells = [r[j] if j < len(r) else "" for r in body]
        try:
            cols[name] = _np.array([float(c) if c != "" else _math.nan for c in cells], dtype=_np.float64)
        except ValueError:
            cols[name] = _np.array(cells, dtype=object)
    return _frame(cols, as_dict)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C stopped :func:`run`: ``result`` is the :class:`SceneResult` of the steps done
    (its checkpoints are on disk, ``stopped`` is True; for a block scene, the
    :class:`BlockSceneResult` of the copies that finished)."""

    def __init__(self, result: Union["SceneResult", "BlockSceneResult"]) -> None:
        super().__init__(f"scene {result.name} stopped; last checkpoint: {result.last_checkpoint}")
        self.result = result


@dataclass
class SceneResult:
    """What :func:`run` returns.

    * ``states``: one dict per saved state (``name``, ``path`` of its checkpoint, ``model``,
      ``balls``, ``porosity``, ``coordination``, ``stress`` (diagonal cell stress, Pa, tension
      positive), ``ratio``, ``bonds``, ``cycles``, ``wall`` (s), ``resumed``, ``stress_ok``);
      ``checkpoints``: ``{state name: path}``.
    * ``lab``: one summary dict per lab run of this scene (the run's ``summary.json``:
      ``peak_stress_pa`` signed, tension positive, ``youngs_modulus_pa``, ``poisson_ratio``,
      bonds broken, ``cycles``, ...); ``lab_checks``: the consistency checks.
    * ``history``: the scene's ``history.csv`` (DataFrame with pandas);
      ``lab_histories``: ``{run name: its history.csv}`` (stress in Pa, tension positive).
    * ``out``: the output folder; ``wall`` (s); ``stopped``: Ctrl-C ended it early.
    """

    name: str
    out: str
    states: List[Dict[str, Any]]
    lab: List[Dict[str, Any]]
    lab_checks: List[Dict[str, Any]]
    sweeps: List[Dict[str, Any]]
    safety_sweeps: List[Dict[str, Any]]
    history: Any
    lab_histories: Dict[str, Any]
    wall: float
    threads: int
    stopped: bool
    raw: Dict[str, Any] = field(repr=False, default_factory=dict)

    @property
    def checkpoints(self) -> Dict[str, str]:
        """``{state name: checkpoint path}``, in the order saved."""
        return {s["name"]: s["path"] for s in self.states}

    @property
    def last_checkpoint(self) -> Optional[str]:
        """The checkpoint saved last (None before the first)."""
        return self.states[-1]["path"] if self.states else None


@dataclass
class BlockSceneResult:
    """What :func:`run` returns for a block scene (``kind = "blocks"``: rigid-block cylinder
    squeeze or plate with a hole), the files being those of ``bondlab run``.

    * ``rows``: one dict per copy and model, as the command line's table: ``geometry``,
      ``model``, ``group``, ``blocks``, ``contacts``, ``e`` and ``nu`` (squeeze rows:
      ``{input, bulk, protocol, literal}``: the middle-half measure, the deck's and, for ν,
      the deck's rule read literally as ``u_r/R``; Young's modulus in Pa), ``judged``
      (``"bulk"`` or ``"deck"``: the measure the pass rule reads), ``hole`` (hole rows:
      ``u_top``, ``u_top_kirsch``, ``u_side``, ``u_side_kirsch``, m, opening positive),
      ``tolerance``, ``pass`` (None when only reported), ``wall_seconds``,
      ``contact_steps_per_second``.
    * ``histories``: ``{file stem: table}`` of the CSV files written (a squeeze's
      ``squeeze-g<group>-<model>``: platen force N, strains, per step; a hole's
      ``hole_profile``: displacements m along the two lines).
    * ``table``: the rows as the Markdown table ``bondlab run`` prints (also ``summary.md``).
    * ``checkpoints``: always empty (the block runner writes none); ``stopped``: Ctrl-C ended
      it early (then ``rows`` and ``histories`` are those of the copies that finished, and
      no ``summary.md`` is written).
    """

    name: str
    out: str
    rows: List[Dict[str, Any]]
    histories: Dict[str, Any]
    table: str
    wall: float
    threads: int
    stopped: bool
    raw: Dict[str, Any] = field(repr=False, default_factory=dict)

    @property
    def checkpoints(self) -> Dict[str, str]:
        """Empty: a block scene saves no state."""
        return {}

    @property
    def last_checkpoint(self) -> Optional[str]:
        """None: a block scene saves no state."""
        return None

    @property
    def passed(self) -> bool:
        """Every judged row passed."""
        return all(r["pass"] is not False for r in self.rows)


def _event_line(kind: str, data: Any) -> Optional[str]:
    """The line of a saved state, a finished lab run or a sweep sample (None otherwise)."""
    if kind == "state":
        st = _json.loads(data)
        return (
            f"{st['name']}: {st['balls']} balls, porosity {st['porosity']:.4f}, "
            f"cycles {st['cycles']}, wall {st['wall']:.2f} s -> {st['path']}"
        )
    if kind == "lab":
        s = _json.loads(data)
        return (
            f"{s['name']}: peak szz {s['peak_stress_pa']:.4e} Pa, E {s['youngs_modulus_pa']:.4e} Pa, "
            f"cycles {s['cycles']}, wall {s['wall_seconds']:.2f} s"
        )
    if kind == "sweep":
        return str(data)
    return None


def _status(cycles: int, ratio: float, s: Sequence[float]) -> str:
    return f"ratio {ratio:.2e}, stress [{s[0]:.3e} {s[1]:.3e} {s[2]:.3e}] Pa"


class _Progress:
    """Shows a scene's progress without tqdm: one line replaced in place in a notebook (an
    IPython display with a display id) or a terminal (carriage return on stderr), plain
    lines in a log (a line per phase and per saved state)."""

    def __init__(self, mode: str) -> None:
        self.mode = mode
        self.handle = None
        self.label = ""
        self.total: Optional[int] = None
        self.t0 = _time.monotonic()
        self.last = 0.0

    def _show(self, text: str, final: bool = False) -> None:
        if self.mode == "notebook":
            from IPython.display import display  # type: ignore

            if self.handle is None:
                self.handle = display({"text/plain": text}, raw=True, display_id=True)
            else:
                self.handle.update({"text/plain": text}, raw=True)
        elif self.mode == "terminal":
            end = "\n" if final else ""
            _sys.stderr.write("\r\x1b[2K" + text + end)
            _sys.stderr.flush()
        elif final:
            print(text, flush=True)

    def __call__(self, kind: str, data: Any) -> None:
        if kind == "phase":
            self.label, self.total = data
            self.t0 = _time.monotonic()
            self.handle = None  # a line of its own per phase
            if self.mode == "lines":
                print(f"{self.label} ...", flush=True)
            else:
                self._show(f"{self.label}: starting")
        elif kind == "progress":
            now = _time.monotonic()
            if now - self.last < 0.2:  # at most 5 updates a second
                return
            self.last = now
            cycles, ratio, s = data
            rate = cycles / max(now - self.t0, 1e-9)
            of = f"/{self.total}" if self.total else ""
            self._show(f"{self.label}: {cycles}{of} cycles, {rate:.0f} cycles/s, {_status(cycles, ratio, s)}")
        elif kind == "running":
            for line in data:
                self._show(line, final=self.mode != "notebook")
        else:
            line = _event_line(kind, data)
            if line is not None:
                self.handle = None  # a line of its own, below the phase's
                self._show(line, final=True)
                self.handle = None


class _TqdmProgress:
    """Shows a scene's progress with ``tqdm.auto``: a bar per phase (a widget in a notebook
    with ipywidgets, a text bar elsewhere), cycles against the phase's cycle count when it has
    one (else a counter with its rate), the ratio and stress as the bar's postfix; the lines
    of saved states and lab runs through ``tqdm.write``."""

    def __init__(self, tqdm: Any) -> None:
        self.tqdm = tqdm
        self.bar = None
        self.done = 0

    def _close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __call__(self, kind: str, data: Any) -> None:
        if kind == "phase":
            self._close()
            label, total = data
            self.bar = self.tqdm(total=total, desc=label, unit="cycle", leave=True)
            self.done = 0
        elif kind == "progress":
            cycles, ratio, s = data
            if self.bar is not None:
                self.bar.update(cycles - self.done)
                self.done = cycles
                self.bar.set_postfix_str(_status(cycles, ratio, s), refresh=False)
        elif kind == "phase_done":
            self._close()
        elif kind == "running":
            for line in data:
                self.tqdm.write(line)
        else:
            line = _event_line(kind, data)
            if line is not None:
                self.tqdm.write(line)


def _progress_mode() -> str:
    """``notebook`` inside a Jupyter kernel, ``terminal`` when stderr is a terminal (and CI
    is not set), ``lines`` otherwise."""
    ip = _sys.modules.get("IPython")
    if ip is not None:
        try:
            shell = ip.get_ipython()  # type: ignore[attr-defined]
            if shell is not None and shell.__class__.__name__ == "ZMQInteractiveShell":
                return "notebook"
        except Exception:
            pass
    if _sys.stderr is not None and _sys.stderr.isatty() and "CI" not in _os.environ:
        return "terminal"
    return "lines"


def _default_progress() -> Callable[[str, Any], None]:
    """``tqdm.auto`` when tqdm is installed, except in a log (no terminal, no notebook),
    where bars would print a line per update; else the plain display of :class:`_Progress`."""
    mode = _progress_mode()
    if mode != "lines":
        try:
            from tqdm.auto import tqdm  # type: ignore
        except ImportError:
            pass
        else:
            return _TqdmProgress(tqdm)
    return _Progress(mode)


def run(
    scene: Union[str, _os.PathLike],
    out: Union[None, str, _os.PathLike] = None,
    threads: Optional[int] = None,
    *,
    resume: bool = False,
    progress: Union[bool, Callable[[str, Any], None]] = True,
    progress_every: int = 50,
    as_dict: bool = False,
) -> Union[SceneResult, BlockSceneResult]:
    """Runs a scene, as ``bondlab run SCENE --out OUT --threads N [--resume]`` does, and
    returns its results (:class:`SceneResult`; :class:`BlockSceneResult` for a block scene,
    ``kind = "blocks"``).

    ``scene`` is a path to a scene TOML file or the TOML text itself (a string with a
    newline; relative ``restore`` files are then relative to the working directory). ``out``
    defaults to ``out/<scene name>``; ``threads`` to every core (results do not depend on it).

    The scene runs on worker threads with the GIL released. ``progress=True`` shows it:
    with tqdm installed, a ``tqdm.auto`` bar per phase (in a notebook or terminal); without,
    an updating line in a notebook or terminal; plain lines in a log. ``False`` is silent; a
    callable gets ``(kind, data)`` for every event (``phase``, ``goal``, ``progress``,
    ``phase_done``, ``state``, ``lab``, ``running``, ``sweep``) on the calling thread.

    Ctrl-C (KeyboardInterrupt) asks the runner to stop: a genesis, ``cycle`` or ``solve``
    step stops within ``progress_every`` cycles, the lab runs of a batch at their next
    history sample (runs already finished stay). The checkpoints written stay (the step cut
    short saves nothing), ``history.csv`` is flushed, and :class:`Interrupted` (a
    KeyboardInterrupt) is raised with the partial result; ``resume=True`` then continues,
    rerunning the step that was cut short from its start. A block scene cannot be cut
    short: Ctrl-C is raised when it ends. Bad input raises :class:`ValueError` with the
    command line's message.
    """
    text = None
    if isinstance(scene, str) and "\n" in scene:
        path, text = "scene.toml", scene
    else:
        path = _os.fspath(scene)
    if progress is True:
        cb: Optional[Callable[[str, Any], None]] = _default_progress()
    elif progress is False or progress is None:
        cb = None
    else:
        cb = progress
    out_s = None if out is None else _os.fspath(out)
    d = _native.run_scene(path, text, out_s, threads, bool(resume), cb, int(progress_every))
    raw = _json.loads(d["result"])
    out_dir = _Path(raw["out"])
    if raw["kind"] == "blocks":
        return _finish(_block_result(raw, out_dir, as_dict), d["error"])
    hist = out_dir / "history.csv"
    lab_hist = {}
    for s in raw["lab"]:
        p = out_dir / s["name"] / "history.csv"
        if p.exists():
            lab_hist[s["name"]] = read_csv(p, as_dict)
    result = SceneResult(
        name=raw["name"],
        out=raw["out"],
        states=raw["states"],
        lab=raw["lab"],
        lab_checks=raw["lab_checks"],
        sweeps=raw["sweeps"],
        safety_sweeps=raw["safety_sweeps"],
        history=read_csv(hist, as_dict) if hist.exists() else _frame({}, as_dict),
        lab_histories=lab_hist,
        wall=raw["wall"],
        threads=raw["threads"],
        stopped=raw["stopped"],
        raw=raw,
    )
    return _finish(result, d["error"])


def _block_result(raw: Dict[str, Any], out_dir: _Path, as_dict: bool) -> BlockSceneResult:
    hist = {p.stem: read_csv(p, as_dict) for p in sorted(out_dir.glob("*.csv"))}
    return BlockSceneResult(
        name=raw["name"],
        out=raw["out"],
        rows=raw["rows"],
        histories=hist,
        table=raw["table"],
        wall=raw["wall"],
        threads=raw["threads"],
        stopped=raw["stopped"],
        raw=raw,
    )


def _finish(result: Any, err: Optional[BaseException]) -> Any:
    if err is not None:
        if isinstance(err, KeyboardInterrupt):
            raise Interrupted(result) from err
        raise err
    return result
