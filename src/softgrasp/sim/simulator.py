"""A stateful convenience wrapper around the simulator's values (``docs/engine.md#simulator``).

:class:`Simulator` holds one :class:`~softgrasp.sim.model.SimModel`, the current
:class:`~softgrasp.sim.model.SimState` and :class:`~softgrasp.sim.model.Control`, and the
:class:`~softgrasp.sim.settings.SolveOptions`, and forwards to
:func:`~softgrasp.sim.step.step`. It exists for interactive use and for callers written
against the original API; the protocols work on the values themselves.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.contacts import ContactFrame
from softgrasp.errors import InvalidConfigError
from softgrasp.sim import _ipc
from softgrasp.sim.model import (
    Control,
    DisplacementDrive,
    Drive,
    ForceDrive,
    FrictionLag,
    SimModel,
    SimState,
)
from softgrasp.sim.scene import Scene
from softgrasp.sim.settings import SolverSettings
from softgrasp.sim.step import StepResult, step

__all__ = ["DisplacementDrive", "ForceDrive", "SimState", "Simulator", "StepResult"]

logger = logging.getLogger(__name__)


class Simulator:
    """One grasp simulation with its current state (a thin wrapper over the values).

    Args:
        scene: Object, material, grasp, gripper, gravity, platform.
        settings: Build-time settings and the default per-solve options.

    Attributes:
        model: The :class:`~softgrasp.sim.model.SimModel` (built once).
        options: The per-solve options every :meth:`step` uses (assign a new value to change
            them).
        state: The current :class:`SimState`; after a squeeze it is the squeezed state a hold or
            shake phase continues from.
        control: The current control without its drive (body load, platform, friction
            anchor); :meth:`step` adds the drive it is given.
        timings: Wall-clock seconds per phase summed over every step so far.
    """

    def __init__(self, scene: Scene, settings: SolverSettings | None = None):
        settings = SolverSettings() if settings is None else settings
        if not isinstance(settings, SolverSettings):
            raise InvalidConfigError(f"Simulator settings must be SolverSettings, got "
                                     f"{type(settings).__name__}")
        self.model = SimModel(scene, settings.model_settings)
        self.options = settings.solve_options
        self.state = self.model.initial_state()
        self.control = self.model.control()
        self._friction: FrictionLag | None = None
        self.timings = {"elastic": 0.0, "contact": 0.0, "solve": 0.0, "other": 0.0}

    # ------------------------------------------------------------------ the values
    @property
    def settings(self) -> SolverSettings:
        """The model's build-time settings and the current options, as one value.

        Assigning settings changes the options; a different build-time setting raises
        :class:`~softgrasp.errors.InvalidConfigError` (it would be ignored: build a new
        simulator instead).
        """
        return SolverSettings.combine(self.model.settings, self.options)

    @settings.setter
    def settings(self, value: SolverSettings) -> None:
        if value.model_settings != self.model.settings:
            changed = [k for k, v in value.model_settings.to_dict().items()
                       if v != getattr(self.model.settings, k)]
            raise InvalidConfigError(
                f"{', '.join(changed)} are build-time settings read once when the model is "
                f"built; build a new Simulator (or SimModel) to change them")
        self.options = value.solve_options

    def set_state(self, state: SimState, control: Control | None = None, *,
                  friction: FrictionLag | None = None) -> None:
        """Replace the state (and the control), e.g. with a protocol's result.

        ``friction`` is the friction linearisation that produced ``state`` (a step's
        :attr:`~softgrasp.sim.step.StepResult.friction`); contact reports use it.
        """
        self.state = state
        if control is not None:
            self.model.check_control(control)
            self.control = control
        self._friction = friction

    @property
    def scene(self) -> Scene:
        return self.model.scene

    @property
    def mesh(self):
        return self.model.mesh

    @property
    def elastic(self):
        return self.model.elastic

    @property
    def masses(self) -> NDArray[np.float64]:
        return self.model.masses

    @property
    def object_mass(self) -> float:
        return self.model.object_mass

    @property
    def surface_ids(self) -> NDArray[np.int64]:
        return self.model.surface_ids

    @property
    def closing_axis(self) -> NDArray[np.float64]:
        return self.model.closing_axis

    @property
    def barrier_stiffness(self) -> float:
        return self.model.barrier_stiffness

    @property
    def contact(self) -> _ipc.ContactModel:
        return self.model.contact

    @property
    def solver(self):
        return self.model.solver

    @property
    def body_acceleration(self) -> NDArray[np.float64]:
        """The current body load per unit mass [m/s^2] (see :meth:`set_body_acceleration`)."""
        return self.control.body_acceleration

    # ------------------------------------------------------------------ control
    def set_body_acceleration(self, acceleration: ArrayLike) -> None:
        """Set the body load per unit mass [m/s^2], object frame: shape (3,) or per vertex
        (vertex_count, 3). It starts as the scene's gravity."""
        control = dataclasses.replace(self.control,
                                      body_acceleration=np.asarray(acceleration, dtype=float))
        self.model.check_control(control)
        self.control = control

    def set_platform(self, on: bool) -> None:
        """Switch the platform on or off (the scene must have one to switch it on)."""
        control = dataclasses.replace(self.control, platform=bool(on))
        self.model.check_control(control)
        self.control = control

    def remove_platform(self) -> None:
        """Switch the platform off (pickup); :meth:`set_platform` switches it back on."""
        self.set_platform(False)

    def anchor_friction(self, state: SimState | None = None) -> None:
        """Measure friction slip from ``state`` (default: now) in every later step (hold/shake).

        Without an anchor each step's reference is the previous step (standard lagged friction,
        which creeps by about eps_v per step, ``docs/engine.md#friction``).
        """
        self.control = dataclasses.replace(
            self.control, friction_anchor=self.state if state is None else state)

    def release_friction_anchor(self) -> None:
        """Go back to previous-step friction references."""
        self.control = dataclasses.replace(self.control, friction_anchor=None)

    # ------------------------------------------------------------------ stepping
    def check_initial_configuration(self) -> None:
        """Raise InvalidGraspError if the open gripper overlaps the object (see
        :meth:`SimModel.check_initial_configuration`)."""
        self.model.check_initial_configuration(self.state)

    def approach(self, *, gap: float | None = None) -> NDArray[np.float64]:
        """Close both fingers to first contact (:meth:`SimModel.approach`); returns the finger
        offsets (2,) [m]."""
        self.state = self.model.approach(self.state, gap=gap)
        return np.array(self.state.finger_offsets)

    def step(self, drive: Drive | None = None, *, step_index: int = 0,
             time_increment: float | None = None, extrapolate: bool = False) -> StepResult:
        """Solve one load (or time) step from :attr:`state` and advance it.

        Args:
            drive: Finger control; None holds the closing DOF where it is.
            step_index: Index used in error messages.
            time_increment: Added to the state time [s]; None adds 1 (a load step) when
                quasi-static and the time step when dynamic (where only that is allowed).
            extrapolate: Use the force predictor (only for :class:`ForceDrive` steps; ignored
                for other drives, as the original API did).

        Raises:
            SolverDivergedError: if Newton fails (the state is left unchanged).
        """
        options = dataclasses.replace(self.options, time_increment=time_increment,
                                      extrapolate=extrapolate and isinstance(drive, ForceDrive))
        result = step(self.model, self.state, dataclasses.replace(self.control, drive=drive),
                      options, index=step_index)
        self.state = result.state
        self._friction = result.friction
        for name, value in result.timings.items():
            self.timings[name] += value
        return result

    # ------------------------------------------------------------------ reporting
    def collision_positions(self, state: SimState | None = None) -> NDArray[np.float64]:
        """Collision-vertex positions [m] (object surface, finger 0, finger 1), (k, 3)."""
        return self.model.collision_positions(self.state if state is None else state)

    def finger_positions(self, state: SimState | None = None) -> list[NDArray[np.float64]]:
        """Vertices of the two finger surfaces at a state [m], object frame."""
        return self.model.finger_positions(self.state if state is None else state)

    def contact_report(self, state: SimState | None = None) -> _ipc.ContactReport:
        """Per-vertex contact forces at a state (default: now), with the friction of the last
        step (see ``ContactReport``)."""
        return self.model.contact_report(self.state if state is None else state,
                                         friction=self._friction,
                                         platform=self.control.platform)

    def closing_force(self, state: SimState | None = None) -> float:
        """Generalised contact force on the closing DOF [N]: the total squeeze force.

        It includes the closing-axis component of the finger friction; at a force-controlled
        equilibrium it equals the commanded force.
        """
        return self.model.closing_force(self.contact_report(state))

    def contact_frame(self, state: SimState | None = None, *,
                      report: _ipc.ContactReport | None = None) -> ContactFrame:
        """Finger-object contacts at a state (see :meth:`SimModel.contact_frame`)."""
        state = self.state if state is None else state
        report = self.contact_report(state) if report is None else report
        return self.model.contact_frame(state, report)
