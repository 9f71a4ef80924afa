"""Damage-aware outcome measures of a grasp: stress, deformation and strain energy.

A stable grasp can still crush a soft object, so DefGraspSim judges grasps by what they do to
the object as well as by whether they hold. This module reduces the per-element fields a
squeeze leaves in a :class:`~softgrasp.contacts.Trajectory` (``positions`` (T, n, 3) [m],
``von_mises`` (T, m) [Pa], ``strain_energy`` (T, m) [J]) and the rest mesh to five numbers at
one frame (the target force):

* peak von Mises stress [Pa]: the largest element value;
* volume-averaged von Mises stress [Pa]: sum_e V_e sigma_e / sum_e V_e with rest volumes V_e;
* maximum and mean deformation [m]: the length of the displacement once the object's best-fit
  rigid motion is removed (the object moves and tilts in the gripper; that is not damage);
* strain energy [J]: the sum of the element energies.

Deformation follows DefGraspSim's ``get_global_deformation_metrics`` (a Kabsch fit of the rest
positions X onto the deformed ones Y, then u_i = R^T (y_i - t) - x_i), with one deliberate
difference: vertices are weighted by their lumped rest volume instead of equally, in the fit and
in the mean, so that a locally refined mesh does not weigh its small elements more. Everything
here is plain numpy on arrays; it never runs a simulation.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidInputError

DAMAGE_COLUMNS = {  # DamageMeasures field -> result column (unit suffix)
    "peak_von_mises": "peak_von_mises_pa",
    "mean_von_mises": "mean_von_mises_pa",
    "max_deformation": "max_deformation_m",
    "mean_deformation": "mean_deformation_m",
    "strain_energy": "strain_energy_j",
}
"""Result-table column of each measure."""


@dataclass(frozen=True)
class DamageMeasures:
    """What a grasp does to the object at one frame.

    Attributes:
        peak_von_mises: Largest element von Mises stress [Pa].
        mean_von_mises: Rest-volume-weighted mean element von Mises stress [Pa].
        max_deformation: Largest vertex displacement with the rigid motion removed [m].
        mean_deformation: Rest-volume-weighted mean of that displacement [m].
        strain_energy: Total elastic strain energy [J].
    """

    peak_von_mises: float
    mean_von_mises: float
    max_deformation: float
    mean_deformation: float
    strain_energy: float

    def as_columns(self) -> dict[str, float]:
        """The measures under their result-table column names (:data:`DAMAGE_COLUMNS`)."""
        return {DAMAGE_COLUMNS[name]: float(value) for name, value in asdict(self).items()}

    @classmethod
    def missing(cls) -> DamageMeasures:
        """All NaN: the frame or the fields are not available."""
        return cls(*([float("nan")] * len(DAMAGE_COLUMNS)))


def _points(name: str, values: ArrayLike, count: int | None = None) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or (count is not None and len(array) != count):
        want = f"({count}, 3)" if count is not None else "(n, 3)"
        raise InvalidInputError(f"{name} must have shape {want}, got {array.shape}")
    if not np.isfinite(array).all():
        raise InvalidInputError(f"{name} contains NaN or inf; pass the positions of a converged "
                                "frame")
    return array


def _weights(weights: ArrayLike | None, count: int) -> NDArray[np.float64]:
    if weights is None:
        return np.full(count, 1.0 / count)
    w = np.asarray(weights, dtype=float)
    if w.shape != (count,) or not np.isfinite(w).all() or (w < 0).any() or not w.sum() > 0:
        raise InvalidInputError(f"weights must be {count} finite numbers >= 0 with a positive "
                                f"sum, got shape {w.shape}")
    return w / w.sum()


def best_rigid_fit(rest: ArrayLike, deformed: ArrayLike, weights: ArrayLike | None = None
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The rigid motion that best maps ``rest`` onto ``deformed`` (weighted Kabsch).

    Args:
        rest: Rest positions X [m], shape (n, 3).
        deformed: Deformed positions Y [m], shape (n, 3).
        weights: Weight per vertex, shape (n,) (default: equal).

    Returns:
        (R, t): a proper rotation, shape (3, 3), and a translation [m], shape (3,), minimising
        sum_i w_i |R x_i + t - y_i|^2.
    """
    x = _points("rest", rest)
    y = _points("deformed", deformed, len(x))
    w = _weights(weights, len(x))
    x_mean, y_mean = w @ x, w @ y
    covariance = (x - x_mean).T @ (w[:, None] * (y - y_mean))
    u, _, vt = np.linalg.svd(covariance)
    flip = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0  # a reflection is not a rigid motion
    rotation = vt.T @ np.diag([1.0, 1.0, flip]) @ u.T
    return rotation, y_mean - rotation @ x_mean


def deformation_field(rest: ArrayLike, deformed: ArrayLike, weights: ArrayLike | None = None
                      ) -> NDArray[np.float64]:
    """Displacement with the best-fit rigid motion removed [m], shape (n, 3), in the rest frame:
    u_i = R^T (y_i - t) - x_i with (R, t) from :func:`best_rigid_fit`."""
    x = _points("rest", rest)
    y = _points("deformed", deformed, len(x))
    rotation, translation = best_rigid_fit(x, y, weights)
    return (y - translation) @ rotation - x


def vertex_average(tets: ArrayLike, tet_values: ArrayLike, tet_volumes: ArrayLike,
                   vertex_count: int) -> NDArray[np.float64]:
    """Per-vertex volume-weighted mean of a per-element field (for colouring a surface),
    shape (vertex_count,); a vertex no element uses gets 0."""
    tets = np.asarray(tets, dtype=np.int64)
    values = np.asarray(tet_values, dtype=float)
    volumes = np.abs(np.asarray(tet_volumes, dtype=float))
    total = np.zeros(vertex_count)
    weight = np.zeros(vertex_count)
    np.add.at(total, tets.ravel(), np.repeat(values * volumes, 4))
    np.add.at(weight, tets.ravel(), np.repeat(volumes, 4))
    return np.divide(total, weight, out=np.zeros(vertex_count), where=weight > 0)


def damage_measures(rest_positions: ArrayLike, tets: ArrayLike, positions: ArrayLike,
                    von_mises: ArrayLike, strain_energy: ArrayLike,
                    tet_volumes: ArrayLike | None = None) -> DamageMeasures:
    """The five measures of one frame (see the module docstring).

    Args:
        rest_positions: Rest vertex positions [m], shape (n, 3).
        tets: Vertex ids of each tet, shape (m, 4).
        positions: Deformed vertex positions at the frame [m], shape (n, 3).
        von_mises: Element von Mises stress at the frame [Pa], shape (m,).
        strain_energy: Element strain energy at the frame [J], shape (m,).
        tet_volumes: Rest volume of each tet [m^3], shape (m,) (default: computed).

    Raises:
        InvalidInputError: on a wrong shape or a non-finite value.
    """
    x = _points("rest_positions", rest_positions)
    y = _points("positions", positions, len(x))
    tets = np.asarray(tets, dtype=np.int64)
    if tets.ndim != 2 or tets.shape[1] != 4 or tets.min(initial=0) < 0 or \
            tets.max(initial=0) >= len(x):
        raise InvalidInputError(f"tets must be (m, 4) vertex ids below {len(x)}, got shape "
                                f"{tets.shape}")
    if tet_volumes is None:
        corners = x[tets]
        tet_volumes = np.linalg.det(corners[:, 1:] - corners[:, :1]) / 6.0
    volumes = np.abs(np.asarray(tet_volumes, dtype=float))
    fields = {"von_mises": von_mises, "strain_energy": strain_energy, "tet_volumes": volumes}
    arrays = {}
    for name, values in fields.items():
        array = np.asarray(values, dtype=float)
        if array.shape != (len(tets),) or not np.isfinite(array).all():
            raise InvalidInputError(f"{name} must be {len(tets)} finite numbers (one per tet), "
                                    f"got shape {array.shape}")
        arrays[name] = array
    stress = arrays["von_mises"]
    lumped = np.zeros(len(x))
    np.add.at(lumped, tets.ravel(), np.repeat(volumes / 4.0, 4))
    lengths = np.linalg.norm(deformation_field(x, y, lumped), axis=1)
    used = lumped > 0
    return DamageMeasures(
        peak_von_mises=float(stress.max()),
        mean_von_mises=float(volumes @ stress / volumes.sum()),
        max_deformation=float(lengths[used].max()),
        mean_deformation=float(lumped @ lengths / lumped.sum()),
        strain_energy=float(arrays["strain_energy"].sum()))


def trajectory_damage(trajectory, rest_positions: ArrayLike, tets: ArrayLike,
                      frame: int, tet_volumes: ArrayLike | None = None) -> DamageMeasures:
    """:func:`damage_measures` of one frame of a trajectory (its ``positions``,
    ``von_mises`` and ``strain_energy`` fields); all NaN when a field is missing or ``frame``
    is outside the trajectory."""
    fields = trajectory.fields
    if not all(name in fields for name in ("positions", "von_mises", "strain_energy")):
        return DamageMeasures.missing()
    if not 0 <= frame < len(trajectory):
        return DamageMeasures.missing()
    return damage_measures(rest_positions, tets, fields["positions"][frame],
                           fields["von_mises"][frame], fields["strain_energy"][frame],
                           tet_volumes)
