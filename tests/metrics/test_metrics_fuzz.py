"""Fuzz: generated frames (NaN, inf, huge and tiny magnitudes, degenerate geometry, odd options)
raise only softgrasp's own errors, and every value that comes back is >= 0 or NaN
(``docs/metrics.md#edge-cases``)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from softgrasp.contacts import ContactFrame
from softgrasp.errors import SoftGraspError
from softgrasp.metrics import frame_metrics

FRAMES = 10_000
MAGNITUDES = (1.0, 1e-3, 1e3, 1e-150, 1e150, 1e-300, 1e300, 1e51, 1e52, 1e-60, 1e60)
GEOMETRIES = ("pads", "pads", "random", "same_point", "collinear", "coplanar", "same_normal")


def _pick(rng: np.random.Generator, options):
    return options[int(rng.integers(len(options)))]


def _odd(rng: np.random.Generator, usual, odd, p: float = 0.15):
    """Usually ``usual``; with probability ``p`` one of the ``odd`` values."""
    return _pick(rng, odd) if rng.random() < p else usual


def generated_case(rng: np.random.Generator) -> tuple[dict, float, dict]:
    """(ContactFrame keyword arguments, torque scale, frame_metrics options) of one case."""
    k = int(rng.integers(0, 11))
    geometry = _pick(rng, GEOMETRIES)
    if geometry == "pads":
        side = np.where(np.arange(k) < k // 2, 1.0, -1.0)
        points = np.column_stack([0.03 * side, rng.uniform(-0.01, 0.01, (k, 2))])
        normals = np.column_stack([-side, rng.normal(0, 0.05, (k, 2))])
        fingers = (side < 0).astype(np.int8)
    else:
        points, normals = rng.normal(0, 0.02, (k, 3)), rng.normal(size=(k, 3))
        fingers = rng.integers(0, 2, k).astype(np.int8)
        if geometry == "same_point" and k:
            points[:] = points[0]
        elif geometry == "collinear":
            points = np.outer(rng.normal(size=k), rng.normal(size=3)) * 0.01
        elif geometry == "coplanar":
            points[:, 2] = 0.0
        elif geometry == "same_normal" and k:
            normals[:] = normals[0]
    points = points * _odd(rng, 1.0, MAGNITUDES, p=0.3)
    normals = normals / np.maximum(np.linalg.norm(normals, axis=1), 1e-300)[:, None]
    forces = rng.uniform(0.0, 2.0, k) * _odd(rng, 1.0, MAGNITUDES, p=0.4)
    if k and rng.random() < 0.15:
        forces[rng.integers(k)] = _pick(rng, (0.0, 5e-324, 1e-12, math.nan, math.inf, -1.0))
    if k and rng.random() < 0.03:
        points[rng.integers(k), rng.integers(3)] = _pick(rng, (math.nan, math.inf))
    com = rng.normal(0, 0.01, 3) * _odd(rng, 1.0, MAGNITUDES, p=0.2)
    if rng.random() < 0.02:
        com[0] = math.nan
    grip = float(forces[np.isfinite(forces)].clip(0, 1e300).sum() / 2) if k else 0.0
    frame = dict(time=0.0, points=points, normals=normals, normal_forces=forces,
                 finger_ids=fingers, object_com=com,
                 object_mass=_odd(rng, 0.2, (1e-300, 1e300, 0.0, -1.0, math.inf, 1e-30), 0.1),
                 grip_force=grip if math.isfinite(grip) else 0.0,
                 closing_axis=_pick(rng, (None, np.array([-1.0, 0, 0]), np.array([0, 0, 1.0]))),
                 lateral_axis=_pick(rng, (None, np.array([0, 1.0, 0]), np.array([-1.0, 0, 0]))))
    length = _odd(rng, 0.05, (1e-300, 1e300, 1e-30, 1e30, 0.0, math.nan, math.inf, -1.0), 0.1)
    options = {"friction": _odd(rng, 0.8, (0.0, 1e-12, 1e12, 0.3, math.nan)),
               "edge_count": _odd(rng, 8, (3, 4, 2, 8.5)),
               "budget": _odd(rng, "BF", ("B0", "B1", "B2", "B3", "BN", "nosuch"), 0.25),
               "reference": _odd(rng, "contacts", ("com", "pressure"), 0.2)}
    if rng.random() < 0.04:
        options["include_b3"] = True
    if rng.random() < 0.05:
        options["gravity"] = _pick(rng, (9.81, 1e300, 1e-300, 0.0, math.nan))
    if rng.random() < 0.05:
        options["torsion_length"] = _pick(rng, (0.0, 0.01, 1e300, -1.0, math.nan))
    return frame, length, options


@pytest.mark.parametrize("block", range(4))
def test_generated_frames_raise_only_softgrasp_errors(block):
    rng = np.random.default_rng(1000 + block)
    outcomes = {"ok": 0, "softgrasp_error": 0}
    for _ in range(FRAMES // 4):
        frame, length, options = generated_case(rng)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")                      # ContactDataWarning
            warnings.simplefilter("error", RuntimeWarning)       # no silent overflow or 0/0
            try:
                metrics = frame_metrics(ContactFrame(**frame), torque_scale=length, **options)
            except SoftGraspError:
                outcomes["softgrasp_error"] += 1
                continue
        outcomes["ok"] += 1
        values = np.array([metrics.epsilon, metrics.volume, metrics.q_sec, metrics.q_dir,
                           metrics.q_sec_uncapped, metrics.q_dir_uncapped, metrics.q_sec_b1,
                           metrics.q_dir_b1, metrics.epsilon_b1, metrics.q_proj,
                           *metrics.radial_loads])
        assert not (values < 0).any(), (frame, length, options, values)
        assert metrics.q_sec <= metrics.q_sec_uncapped or math.isnan(metrics.q_sec)
    # The generator must reach the metrics most of the time, not only the input checks.
    assert outcomes["ok"] > 0.4 * FRAMES / 4, outcomes
