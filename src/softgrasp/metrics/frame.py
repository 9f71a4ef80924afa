"""All metrics of a contact frame in one call, and their time series over a trajectory.

Definitions: ``docs/metrics.md``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, fields
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from softgrasp.contacts import ContactFrame, Trajectory
from softgrasp.errors import InvalidInputError
from softgrasp.metrics.epsilon import HullStatus, hull_metrics
from softgrasp.metrics.gravity import (
    STANDARD_GRAVITY,
    gravity_quality,
    projected_quality,
    rescaled_quality,
)
from softgrasp.tolerances import DEFAULT_TOLERANCES, Tolerances
from softgrasp.wrench.cones import DEFAULT_EDGE_COUNT, DEFAULT_FRICTION
from softgrasp.wrench.gws import (
    DEFAULT_BUDGET,
    Budget,
    WrenchSpace,
    b1_multiple,
    check_budget,
    check_torque_scale,
    contact_wrenches,
    frame_wrench_space,
)

INCLUDE_B3_DEFAULT = False
"""B3 needs ~40 LPs per frame (10–40x the cost of everything else), so it is opt-in."""

B1_FIELDS = MappingProxyType({
    "epsilon": "epsilon_b1", "volume": "volume_b1", "q_sec": "q_sec_b1", "q_dir": "q_dir_b1",
    "q_sec_uncapped": "q_sec_b1_uncapped", "q_dir_uncapped": "q_dir_b1_uncapped"})
"""Field of ``budget`` -> the :class:`FrameMetrics` field of the same metric with B1."""


@dataclass(frozen=True, eq=False)
class FrameMetrics:
    """Every metric of one :class:`~softgrasp.contacts.ContactFrame` (``docs/metrics.md``).

    The plain fields (epsilon, volume, q_sec, ...) are for ``budget``, the default
    :data:`~softgrasp.wrench.DEFAULT_BUDGET` (BF) unless another was asked for; the ``*_b1``
    fields are the same metrics with the paper's budget B1 (NaN if skipped); ``*_b3`` the
    optional L-infinity budget. Capped values (q_sec, q_dir) stop at the object's weight (the
    paper's definition); the ``*_uncapped`` margins keep ranking grasps above it
    (docs/metrics.md#caps).

    Attributes:
        time: Frame time [s].
        grip_force: Grip force of the frame [N].
        contact_count: Contacts used (after preprocessing).
        dropped_contact_count: Contacts dropped by preprocessing (tiny force, bad normal).
        flipped_normal_count: Normals reversed against the closing axis.
        finger_count: Fingers with at least one kept contact (0, 1, 2).
        epsilon: Ferrari–Canny epsilon [N] (0 unless force closure; NaN if qhull failed).
        volume: 6D hull volume [N^6] (0 without a full-dimensional hull; NaN if qhull failed;
            inf past the float range).
        force_closure: Origin strictly inside the GWS.
        hull_status: Why epsilon is what it is.
        q_sec: min(rho_in(F_sec), m g r_K) [N] for ``budget``.
        q_dir: min_j min(s*(d_j), m g) [N] for ``budget``.
        q_sec_uncapped: rho_in(F_sec) [N] for ``budget``.
        q_dir_uncapped: min_j s*(d_j) [N] for ``budget``.
        epsilon_b1: epsilon [N] with budget B1 (this and the other ``*_b1`` fields are NaN when
            ``include_b1=False``).
        volume_b1: volume [N^6] with budget B1.
        q_sec_b1: Q_sec [N] with budget B1 (the paper's Q).
        q_dir_b1: Q_dir [N] with budget B1.
        q_sec_b1_uncapped: rho_in(F_sec) [N] with budget B1.
        q_dir_b1_uncapped: min_j s*(d_j) [N] with budget B1.
        q_sec_b3: Q_sec of the L-infinity budget B3 [N]; NaN when not computed.
        q_dir_b3: Q_dir of B3 [N]; NaN when not computed.
        q_sec_b3_uncapped: rho_in(F_sec) of B3 [N]; NaN when not computed.
        q_dir_b3_uncapped: min_j s*(d_j) of B3 [N]; NaN when not computed.
        q_proj: Ablation Q_proj = min(rho_in(conv{f_ik}), m g r_K) [N] for ``budget``
            (ignores torques).
        q_proj_uncapped: rho_in(conv{f_ik}) [N].
        radial_loads: s*(d_j) [N] for ``budget``, shape (16,).
        gravity_method: ``"hull"``, ``"lp"`` or ``"none"``.
        budget: Budget of the plain fields (a :class:`~softgrasp.wrench.Budget` value).
        reference: Torque reference point choice.
        flags: Notes: ``"joggled"``, ``"single_finger"``, ``"no_contacts"``, gravity flags
            (``"origin_outside"``, ...), B1 flags prefixed ``"b1:"`` (only when ``budget`` does
            not rescale B1), B3 flags prefixed ``"b3:"``.
    """

    time: float
    grip_force: float
    contact_count: int
    dropped_contact_count: int
    flipped_normal_count: int
    finger_count: int
    epsilon: float
    volume: float
    force_closure: bool
    hull_status: HullStatus
    q_sec: float
    q_dir: float
    q_sec_uncapped: float
    q_dir_uncapped: float
    epsilon_b1: float
    volume_b1: float
    q_sec_b1: float
    q_dir_b1: float
    q_sec_b1_uncapped: float
    q_dir_b1_uncapped: float
    q_sec_b3: float
    q_dir_b3: float
    q_sec_b3_uncapped: float
    q_dir_b3_uncapped: float
    q_proj: float
    q_proj_uncapped: float
    radial_loads: NDArray[np.float64]
    gravity_method: str
    budget: str
    reference: str
    flags: tuple[str, ...]

    def as_dict(self) -> dict[str, float | int | bool | str]:
        """Plain JSON-able values: floats, ints, bools, strings (flags joined by ``;``).

        ``radial_loads`` becomes ``radial_load_00`` .. ``radial_load_15``.
        """
        out: dict[str, float | int | bool | str] = {}
        for item in fields(self):
            value = getattr(self, item.name)
            if item.name == "radial_loads":
                out.update({f"radial_load_{j:02d}": float(v) for j, v in enumerate(value)})
            elif item.name == "flags":
                out["flags"] = ";".join(value)
            elif isinstance(value, HullStatus):
                out[item.name] = value.value
            elif isinstance(value, bool):
                out[item.name] = value
            elif isinstance(value, str):
                out[item.name] = str(value)          # a Budget becomes its plain value
            elif isinstance(value, int | np.integer):
                out[item.name] = int(value)
            else:
                out[item.name] = float(value)
        return out


def _b3_values(space: WrenchSpace, frame: ContactFrame, gravity: float,
               tolerances: Tolerances) -> tuple[tuple[float, float, float, float], tuple[str, ...]]:
    """B3 metrics from a B1 wrench space: same rows, per-contact budgets."""
    b3 = WrenchSpace(space.wrenches, space.owner, space.reference_point, space.torque_scale,
                     Budget.B3, space.contact_count)
    result = gravity_quality(b3, com=frame.object_com, mass=frame.object_mass, gravity=gravity,
                             tolerances=tolerances)
    return ((result.q_sec, result.q_dir, result.q_sec_uncapped, result.q_dir_uncapped),
            tuple(f"b3:{flag}" for flag in result.flags))


def _rescaled_space(space: WrenchSpace, factor: float, budget: Budget) -> WrenchSpace:
    """``space`` with every wrench times ``factor`` (a budget that rescales B1)."""
    return WrenchSpace(factor * space.wrenches, space.owner, space.reference_point,
                       space.torque_scale, budget, space.contact_count)


def frame_metrics(
    frame: ContactFrame,
    *,
    torque_scale: float,
    friction: float = DEFAULT_FRICTION,
    edge_count: int = DEFAULT_EDGE_COUNT,
    budget: str = DEFAULT_BUDGET,
    reference: str = "contacts",
    include_b1: bool = True,
    include_b3: bool = INCLUDE_B3_DEFAULT,
    circumscribed: bool = False,
    torsion_length: float | None = None,
    gravity: float = STANDARD_GRAVITY,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
) -> FrameMetrics:
    """Epsilon, volume, force closure, Q_sec and Q_dir (capped and uncapped) for ``budget`` and
    for B1, optionally Q for B3 (``docs/metrics.md#epsilon``).

    One 6D hull per budget: BF (the default), B0 and B2 build their own, B1's gives every value
    of B1 and of BN (exactly n times B1, docs/metrics.md#budgets). LPs run only when the
    affine rank is < 6, qhull failed, or for B3.

    Args:
        frame: The contacts (object frame, z up).
        torque_scale: L [m], fixed per object (docs/metrics.md#wrenches).
        friction: mu.
        edge_count: Cone edges K.
        budget: ``"BF"`` (default), ``"B1"`` (the paper), ``"BN"``, ``"B0"`` or ``"B2"`` for
            the plain fields (epsilon, V and Q).
        reference: ``"contacts"`` (default, paper), ``"com"`` or ``"pressure"``.
        include_b1: Also the ``*_b1`` fields (the paper's budget; one more hull unless
            ``budget`` rescales B1); NaN when False.
        include_b3: Also compute Q_sec / Q_dir for the L-infinity budget B3 (LPs; slow).
        circumscribed: Circumscribed friction cones.
        torsion_length: Soft-finger torsion length gamma [m], or None (off).
        gravity: g [m/s^2].
        tolerances: Shared tolerances.

    Raises:
        InvalidInputError: for L <= 0, budget ``"B3"`` (use ``include_b3``) or other bad options.
    """
    length = check_torque_scale(torque_scale)
    budget = check_budget(budget)
    if budget is Budget.B3:
        raise InvalidInputError("budget='B3' has no hull; use another budget with include_b3=True")
    options = {"torque_scale": length, "friction": friction, "edge_count": edge_count,
               "reference": reference, "circumscribed": circumscribed,
               "torsion_length": torsion_length, "tolerances": tolerances}
    measured, prepared = frame_wrench_space(frame, budget=Budget.B1, **options)
    flags: list[str] = []
    if prepared.contact_count == 0:
        flags.append("no_contacts")
    elif prepared.finger_count == 1:
        flags.append("single_finger")
    gravity_options = {"com": frame.object_com, "mass": frame.object_mass, "gravity": gravity,
                       "tolerances": tolerances}
    factor = b1_multiple(budget, prepared.contact_count)
    hull_b1 = result_b1 = None
    if include_b1 or factor is not None:
        hull_b1 = hull_metrics(measured.wrenches, tolerances=tolerances)
        result_b1 = gravity_quality(measured, hull=hull_b1, **gravity_options)
    if factor is None:                      # BF, B0, B2: a GWS of its own
        space = contact_wrenches(    # the prepared contacts again: no second preprocessing
            prepared.points, prepared.normals, prepared.normal_forces, torque_scale=length,
            reference_point=measured.reference_point, friction=friction, edge_count=edge_count,
            budget=budget, lateral_axis=frame.lateral_axis, circumscribed=circumscribed,
            torsion_length=torsion_length, finger_ids=prepared.finger_ids)
        hull = hull_metrics(space.wrenches, tolerances=tolerances)
        result = gravity_quality(space, hull=hull, **gravity_options)
        if result_b1 is not None:
            flags.extend(f"b1:{flag}" for flag in result_b1.flags)
    else:                                   # exactly factor x B1: no second hull or LP
        space = _rescaled_space(measured, factor, budget)
        hull = hull_b1.scaled(factor)
        result = rescaled_quality(result_b1, factor, mass=frame.object_mass, gravity=gravity)
    if hull.joggled:
        flags.append("joggled")
    flags.extend(result.flags)
    q_proj = projected_quality(space, mass=frame.object_mass, gravity=gravity,
                               tolerances=tolerances)
    b3 = (math.nan,) * 4
    if include_b3:
        if prepared.contact_count == 0:
            b3 = (0.0,) * 4
        else:
            b3, b3_flags = _b3_values(measured, frame, gravity, tolerances)
            flags.extend(b3_flags)
    return FrameMetrics(
        time=frame.time,
        grip_force=frame.grip_force,
        contact_count=prepared.contact_count,
        dropped_contact_count=prepared.dropped_count,
        flipped_normal_count=prepared.flipped_count,
        finger_count=prepared.finger_count,
        epsilon=hull.epsilon,
        volume=hull.volume,
        force_closure=hull.force_closure,
        hull_status=hull.status,
        q_sec=result.q_sec,
        q_dir=result.q_dir,
        q_sec_uncapped=result.q_sec_uncapped,
        q_dir_uncapped=result.q_dir_uncapped,
        epsilon_b1=hull_b1.epsilon if hull_b1 else math.nan,
        volume_b1=hull_b1.volume if hull_b1 else math.nan,
        q_sec_b1=result_b1.q_sec if result_b1 else math.nan,
        q_dir_b1=result_b1.q_dir if result_b1 else math.nan,
        q_sec_b1_uncapped=result_b1.q_sec_uncapped if result_b1 else math.nan,
        q_dir_b1_uncapped=result_b1.q_dir_uncapped if result_b1 else math.nan,
        q_sec_b3=b3[0],
        q_dir_b3=b3[1],
        q_sec_b3_uncapped=b3[2],
        q_dir_b3_uncapped=b3[3],
        q_proj=q_proj[0],
        q_proj_uncapped=q_proj[1],
        radial_loads=result.radial_loads,
        gravity_method=result.method,
        budget=budget,
        reference=reference,
        flags=tuple(flags),
    )


@dataclass(frozen=True, eq=False)
class MetricSeries(Sequence):
    """Per-frame :class:`FrameMetrics` of a trajectory; a sequence with column access.

    Attributes:
        frames: One :class:`FrameMetrics` per trajectory frame, in order.
    """

    frames: tuple[FrameMetrics, ...]

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, index):
        return self.frames[index]

    def __iter__(self) -> Iterator[FrameMetrics]:
        return iter(self.frames)

    def squeeze_slice(self, target_force: float | None = None) -> slice:
        """Frames of the squeeze for protocol P1: from the first frame with contacts on both
        fingers to the first frame whose grip force reaches ``target_force`` [N] (inclusive; to
        the end if None or never reached). Empty if both fingers never touch."""
        both = np.flatnonzero(self.column("finger_count") == 2)
        if both.size == 0:
            return slice(0, 0)
        stop = len(self)
        if target_force is not None:
            reached = np.flatnonzero(self.column("grip_force") >= target_force)
            if reached.size:
                stop = int(reached[0]) + 1
        return slice(int(both[0]), max(int(both[0]), stop))

    def value_at_force(self, name: str, target_force: float, *, window: int = 1) -> float:
        """Protocol P2 scalar: ``name`` at the first frame whose grip force reaches
        ``target_force`` [N]; with ``window`` > 1 the mean over the ``window`` frames ending there
        (a smoothing option that must be stated). NaN if the force is never reached."""
        reached = np.flatnonzero(self.column("grip_force") >= target_force)
        if reached.size == 0:
            return math.nan
        end = int(reached[0]) + 1
        return float(np.mean(self.column(name)[max(0, end - int(window)):end]))

    def column(self, name: str) -> NDArray:
        """One field over the frames, shape (frame_count,); radial_loads: (frame_count, 16).

        ``hull_status`` gives its string values and ``flags`` the ``;``-joined strings.

        Raises:
            KeyError: for an unknown field name.
        """
        if name not in {item.name for item in fields(FrameMetrics)}:
            raise KeyError(f"FrameMetrics has no field {name!r}")
        if name == "radial_loads":
            return np.array([m.radial_loads for m in self.frames]).reshape(len(self), -1)
        values = [getattr(m, name) for m in self.frames]
        if name == "hull_status":
            values = [v.value for v in values]
        elif name == "flags":
            values = [";".join(v) for v in values]
        return np.array(values)


def trajectory_metrics(traj: Trajectory, **options) -> MetricSeries:
    """:func:`frame_metrics` of every frame, with ``torque_scale = traj.torque_scale``.

    Args:
        traj: The trajectory.
        **options: Keyword options of :func:`frame_metrics` (except ``torque_scale``).
    """
    return MetricSeries(tuple(frame_metrics(frame, torque_scale=traj.torque_scale, **options)
                              for frame in traj.frames))


def metrics_at_force(
    traj: Trajectory, target_force: float, **options
) -> tuple[int, FrameMetrics] | None:
    """Metrics at the first frame whose grip force reaches ``target_force`` [N] (paper protocol).

    Returns:
        (frame index, metrics), or None if the grip force never reaches the target.
    """
    index = traj.frame_at_force(target_force)
    if index is None:
        return None
    return index, frame_metrics(traj.frames[index], torque_scale=traj.torque_scale, **options)
