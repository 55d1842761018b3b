"""Type stubs of the module ``fj`` (fjpy, a compiled extension): fj's
position-only backstepping controllers for flexible-joint arms and its
simulator. maturin ships this file in the wheel as ``fj/__init__.pyi``
with a ``py.typed`` marker. Every array comes back as a float64 numpy
array; every vector argument takes anything ``numpy.asarray`` turns into
one (a list, a tuple, an array) of one value per joint.

Exceptions, one class per cause:

- ``InputError(ValueError)``: an argument that is not what the call needs
  (NaN, a wrong length, an unknown model or gain, dt <= 0);
- ``ModelFileError(InputError)``: ``Model.load`` could not read the file or
  it fails fj's checks (the message says where, as file:line:col);
- ``StepRefused(ValueError)``: ``reset``/``step`` refused inputs of the
  right form (dt beyond ``max_dt``, a law output that is not finite, a
  failed prediction); the controller's state is unchanged;
- ``SimulationError(RuntimeError)``: ``simulate`` stopped (the loop
  diverged or the integrator failed).
"""

from os import PathLike
from typing import Any, Literal, Mapping, Sequence, final

import numpy as np
import numpy.typing as npt

__version__: str

#: A float64 numpy array.
Array = npt.NDArray[np.float64]
#: A number for every joint, or one value per joint.
PerJoint = float | npt.ArrayLike
#: A model name (``models()``) or a model (``Model``).
ModelLike = str | Model

class InputError(ValueError): ...
class ModelFileError(InputError): ...
class StepRefused(ValueError): ...
class SimulationError(RuntimeError): ...

def models() -> list[str]:
    """The names of the models compiled into fj."""

@final
class Model:
    """A model fj controls and simulates: ``Model(name)`` for one compiled
    in, ``Model.load(path)`` for a model file that is not (its law and arm
    evaluated from fj's expression graph: the same numbers, slower)."""

    def __init__(self, name: str) -> None: ...
    @staticmethod
    def load(path: str | PathLike[str]) -> Model:
        """Loads, checks and builds a model file; raises ModelFileError."""
    @property
    def name(self) -> str: ...
    @property
    def n(self) -> int: ...
    @property
    def interpreted(self) -> bool: ...
    @property
    def path(self) -> str | None: ...

class Controller:
    """The paper's position-only backstepping controller of one model,
    stepped at a fixed rate (zero-order hold on the torque)."""

    def __init__(
        self,
        model: ModelLike,
        gains: Mapping[str, PerJoint] | None = None,
        *,
        delay: float = 0.0,
        measurement_delay: float = 0.0,
        friction: Mapping[str, PerJoint] | None = None,
        compensation: Literal["predict", "observer"] = "predict",
        friction_feedforward: bool = True,
    ) -> None: ...
    def set_drive(
        self,
        delay: float = 0.0,
        measurement_delay: float = 0.0,
        friction: Mapping[str, PerJoint] | None = None,
    ) -> None: ...
    @property
    def drive(self) -> dict[str, Any]: ...
    compensation: Literal["predict", "observer"]
    friction_feedforward: bool
    @property
    def name(self) -> str: ...
    @property
    def n(self) -> int: ...
    @property
    def stiffness(self) -> Array: ...
    @property
    def actuator_inertia(self) -> Array: ...
    @property
    def actuator_damping(self) -> Array: ...
    @property
    def position_limits(self) -> tuple[Array, Array] | None: ...
    @property
    def model_torque_limits(self) -> Array | None: ...
    @property
    def torque_limits(self) -> Array | None: ...
    @torque_limits.setter
    def torque_limits(self, value: PerJoint | None) -> None: ...
    @property
    def scenario(self) -> dict[str, Any]: ...
    @property
    def gains(self) -> dict[str, Array]: ...
    @gains.setter
    def gains(self, value: Mapping[str, PerJoint]) -> None: ...
    @property
    def default_gains(self) -> dict[str, Array]: ...
    def gain(self, name: str) -> Array: ...
    def set_gain(self, name: str, value: PerJoint) -> None: ...
    @property
    def max_dt(self) -> float: ...
    @property
    def t(self) -> float: ...
    @property
    def p1(self) -> Array: ...
    @property
    def p2(self) -> Array: ...
    def reference(self, t: float) -> Array:
        """The scenario's reference at t as a (5, n) array."""
    def reset(
        self,
        q1: npt.ArrayLike,
        x1: npt.ArrayLike,
        t: float = 0.0,
        reference: npt.ArrayLike | None = None,
    ) -> None: ...
    def step(
        self,
        dt: float,
        q1: npt.ArrayLike,
        x1: npt.ArrayLike,
        t: float | None = None,
        reference: npt.ArrayLike | None = None,
    ) -> Array:
        """One sample: the torque u (N m) to hold for dt seconds."""
    def inertia(self, q1: npt.ArrayLike) -> Array: ...
    def coriolis(self, q1: npt.ArrayLike, dq1: npt.ArrayLike) -> Array: ...
    def gravity(self, q1: npt.ArrayLike) -> Array: ...

@final
class Trajectory:
    """A planner's waypoints as a reference continuous to its fourth
    derivative."""

    def __init__(
        self,
        times: npt.ArrayLike,
        positions: npt.ArrayLike,
        velocities: npt.ArrayLike | None = None,
        accelerations: npt.ArrayLike | None = None,
    ) -> None: ...
    def sample(self, t: float) -> Array: ...
    def sample_many(self, ts: npt.ArrayLike) -> Array: ...
    @property
    def joints(self) -> int: ...
    @property
    def start(self) -> float: ...
    @property
    def end(self) -> float: ...
    @property
    def times(self) -> Array: ...
    @property
    def positions(self) -> Array: ...
    def __len__(self) -> int: ...

class ReferenceFilter:
    """Streamed set-points in, a reference within velocity, acceleration
    and jerk limits out."""

    def __init__(
        self,
        start: npt.ArrayLike,
        velocity: PerJoint,
        acceleration: PerJoint,
        jerk: PerJoint,
        min_duration: float = 0.05,
        max_duration: float = 60.0,
    ) -> None: ...
    def set_point(self, t: float, target: Sequence[float] | npt.ArrayLike) -> None: ...
    def sample(self, t: float) -> Array: ...
    def sample_many(self, ts: npt.ArrayLike) -> Array: ...
    @property
    def joints(self) -> int: ...
    @property
    def within_limits(self) -> bool: ...
    @property
    def peak_ratio(self) -> float: ...
    @property
    def arrival(self) -> float: ...
    @property
    def target(self) -> Array: ...

def simulate(
    model: ModelLike,
    rate: float | None = None,
    duration: float | None = None,
    gains: Mapping[str, PerJoint] | None = None,
    limit_torque: bool = True,
    torque_limits: PerJoint | None = None,
    output_step: float = 0.01,
    integrator: Literal["dp", "rk4"] = "dp",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    dt: float = 1e-4,
    delay: float | None = None,
    measurement_delay: float | None = None,
    friction: Mapping[str, PerJoint] | None = None,
    ideal_drive: bool = False,
    compensation: Literal["predict", "observer", "none"] = "predict",
    friction_feedforward: bool = True,
    trajectory: Trajectory | None = None,
) -> dict[str, Any]:
    """The model's scenario under its controller by fj's simulator: a dict
    of numpy arrays (t, q1, dq1, x1, x2, q1d, q1d_dot, e1, u, p1, p2,
    r1_tilde, x2_tilde), summary, samples, saturated."""
