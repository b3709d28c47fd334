"""Type stubs of bondlab. Units are SI; tension positive (compression negative); contact frame
(n, t1, t2), motion of end 2 relative to end 1 (opening positive), forces and moments on end 1."""

import os
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

__version__: str

History = Any
"""A history table: a pandas DataFrame when pandas is installed, else ``Dict[str, np.ndarray]``
(float64 for numbers, NaN for empty CSV cells; object arrays of str for ``contact``,
``bond_status``, ``events``; int64 for ``step``)."""

PropertyValue = Union[float, int, bool, Sequence[float], Sequence[Sequence[float]]]
"""A number (or bool), ``[x, y, z]`` (contact-frame components) or ``[[m, d], ...]``."""

def models() -> List[Dict[str, Any]]:
    """The built-in models: ``name``, ``description``, ``properties`` (each ``name``, ``unit``
    (SI), ``default``, ``range``, ``access`` ``rw``/``ro``, ``description``)."""

def columns() -> Dict[str, str]:
    """``{column: SI unit}`` of every history column, in CSV order."""

def protocols() -> Dict[str, str]:
    """``{name: description}`` of the named single-contact protocols."""

class Model:
    """A model by name with property overrides, checked at once (``ValueError`` with the
    command line's ``--set name=value`` message)."""

    name: str
    overrides: List[Tuple[str, PropertyValue]]
    def __init__(self, name: str, **properties: PropertyValue) -> None: ...
    @property
    def values(self) -> Dict[str, PropertyValue]:
        """Read-write property values (defaults with the overrides), in the units of
        :func:`models`."""
    def with_(self, **properties: PropertyValue) -> Model: ...

class ProtocolResult:
    name: str
    model: str
    history: History
    """Long table, one row per contact per record; CSV columns and units (:func:`columns`;
    a DataFrame also carries them as ``attrs["units"]``)."""
    summary: List[Dict[str, Any]]
    """Per contact: peak_tension / peak_compression ``{force N (tension +), stress Pa, step,
    normal_displacement m}``, peak_shear_force N, failure_mode, opening_at_breakage m,
    breakage_step, dissipated ``{mechanism: J}``, total_dissipated J, strain_energy J,
    work J, final_status, final_normal_force N, final_shear_force N, final_active."""
    checks: List[Dict[str, Any]]
    files: List[str]
    text: str
    @property
    def passed(self) -> bool: ...
    def contact(self, label: str) -> History: ...

def protocol(
    name: Union[str, os.PathLike[str]],
    model: Union[None, str, Model] = None,
    out: Union[None, str, os.PathLike[str]] = None,
    *,
    as_dict: bool = False,
) -> ProtocolResult:
    """A named protocol (``model``: name or :class:`Model`), or a TOML protocol (a ``.toml``
    path or the TOML text; its ``model`` key names the model). GIL released while it runs."""

class Contact:
    """One contact stepped under imposed motion: velocity m/s, spin rad/s, contact frame,
    end 2 relative to end 1 (``velocity[0] > 0`` opens)."""

    dt: float
    """Timestep (s)."""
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
        """Radii r1, r2, r (m), face area (m²) and length (m), gap (m, negative = overlap),
        inertial_mass (kg, dashpots only)."""
    @property
    def model(self) -> str: ...
    @property
    def steps(self) -> int: ...
    def move(
        self,
        steps: int,
        velocity: Sequence[float] = (0.0, 0.0, 0.0),
        spin: Sequence[float] = (0.0, 0.0, 0.0),
        record_every: int = 1,
    ) -> History:
        """``steps`` steps at constant rates (m/s, rad/s) in one call; the records taken
        every ``record_every`` steps and at the last."""
    def step(self, du: Sequence[float] = (0.0, 0.0, 0.0), dtheta: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """One step with increments du (m) and dtheta (rad)."""
    def record(self) -> Dict[str, Any]:
        """The current state as ``{column: value}`` (forces N on end 1, tension positive)."""

def read_csv(path: Union[str, os.PathLike[str]], as_dict: bool = False) -> History:
    """A bondlab CSV read back exactly (round-trip floats, empty cells NaN)."""

class SceneResult:
    name: str
    out: str
    states: List[Dict[str, Any]]
    """Saved states: name, path, model, balls, porosity, coordination, stress (diagonal cell
    stress, Pa, tension positive), ratio, bonds, cycles, total_cycles, wall (s), resumed,
    stress_ok."""
    lab: List[Dict[str, Any]]
    """Lab run summaries (summary.json): peak_stress_pa (signed, tension positive),
    strain_at_peak, youngs_modulus_pa, poisson_ratio, bonds broken, cycles, wall_seconds, ..."""
    lab_checks: List[Dict[str, Any]]
    sweeps: List[Dict[str, Any]]
    safety_sweeps: List[Dict[str, Any]]
    history: History
    lab_histories: Dict[str, History]
    wall: float
    threads: int
    stopped: bool
    raw: Dict[str, Any]
    @property
    def checkpoints(self) -> Dict[str, str]: ...
    @property
    def last_checkpoint(self) -> Optional[str]: ...

class Interrupted(KeyboardInterrupt):
    """Ctrl-C stopped :func:`run`; ``result`` holds what was done (checkpoints on disk)."""

    result: SceneResult
    def __init__(self, result: SceneResult) -> None: ...

def run(
    scene: Union[str, os.PathLike[str]],
    out: Union[None, str, os.PathLike[str]] = None,
    threads: Optional[int] = None,
    *,
    resume: bool = False,
    progress: Union[bool, Callable[[str, Any], None]] = True,
    progress_every: int = 50,
    as_dict: bool = False,
) -> SceneResult:
    """Runs a scene (path or TOML text) as ``bondlab run`` does, GIL released, with progress;
    Ctrl-C stops at the next step boundary and raises :class:`Interrupted`."""
