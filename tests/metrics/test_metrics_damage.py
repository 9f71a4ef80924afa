"""Damage measures against hand-computed answers: rigid motions deform nothing, stretches the
known amount, stress and energy aggregate as written."""

import math

import numpy as np
import pytest

from softgrasp.errors import InvalidInputError
from softgrasp.geometry.primitives import box_tet_mesh
from softgrasp.metrics.damage import (
    DAMAGE_COLUMNS,
    DamageMeasures,
    best_rigid_fit,
    damage_measures,
    deformation_field,
    trajectory_damage,
    vertex_average,
)


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


BOX = box_tet_mesh([0.04, 0.02, 0.06], [2, 2, 3], center=(0.01, -0.02, 0.03))


def measures(positions, stress=None, energy=None):
    m = BOX.tet_count
    return damage_measures(BOX.rest_positions, BOX.tets, positions,
                           np.zeros(m) if stress is None else stress,
                           np.zeros(m) if energy is None else energy)


def test_a_rigidly_moved_mesh_has_no_deformation():
    R = rotation([1, 2, -0.5], 0.7)
    t = np.array([0.3, -0.1, 0.05])
    moved = BOX.rest_positions @ R.T + t
    fit_R, fit_t = best_rigid_fit(BOX.rest_positions, moved)
    np.testing.assert_allclose(fit_R, R, atol=1e-12)
    np.testing.assert_allclose(fit_t, t, atol=1e-12)
    np.testing.assert_allclose(deformation_field(BOX.rest_positions, moved), 0, atol=1e-12)
    result = measures(moved)
    assert result.max_deformation < 1e-12 and result.mean_deformation < 1e-12


def test_a_uniform_stretch_deforms_by_the_known_amount_whatever_the_rigid_motion():
    e = 0.02
    c = np.array([0.01, -0.02, 0.03])  # the box centre = its centre of volume
    stretched = c + (1 + e) * (BOX.rest_positions - c)
    half_diagonal = math.sqrt(0.02 ** 2 + 0.01 ** 2 + 0.03 ** 2)  # by hand: corners
    result = measures(stretched)
    assert result.max_deformation == pytest.approx(e * half_diagonal, rel=1e-12)
    # the mean is the volume-weighted mean distance from the centre, times e
    lumped = BOX.lumped_vertex_volumes
    distance = np.linalg.norm(BOX.rest_positions - c, axis=1)
    assert result.mean_deformation == pytest.approx(e * lumped @ distance / lumped.sum(),
                                                    rel=1e-12)
    R = rotation([0, 1, 1], -1.1)
    moved = measures(stretched @ R.T + [0.5, 0.0, -0.2])
    assert moved.max_deformation == pytest.approx(result.max_deformation, rel=1e-10)
    assert moved.mean_deformation == pytest.approx(result.mean_deformation, rel=1e-10)
    # a stretch along x alone, vertices weighted equally (the grid is symmetric, so the best
    # fit is the identity): the corners move by e * (half the x size)
    uniaxial = BOX.rest_positions.copy()
    uniaxial[:, 0] = c[0] + (1 + e) * (uniaxial[:, 0] - c[0])
    field = deformation_field(BOX.rest_positions, uniaxial)
    assert np.linalg.norm(field, axis=1).max() == pytest.approx(e * 0.02, rel=1e-12)


def test_a_regular_tetrahedron_stretched_has_max_equal_to_mean():
    s = 0.05
    x = s / math.sqrt(8) * np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    tets = np.array([[0, 1, 2, 3]])
    if np.linalg.det(x[1:] - x[0]) < 0:
        tets = np.array([[0, 2, 1, 3]])
    e = 0.1
    result = damage_measures(x, tets, (1 + e) * x, [10.0], [2e-3])
    circumradius = s * math.sqrt(6) / 4
    assert result.max_deformation == pytest.approx(e * circumradius, rel=1e-12)
    assert result.mean_deformation == pytest.approx(e * circumradius, rel=1e-12)
    assert result.peak_von_mises == 10.0 and result.strain_energy == pytest.approx(2e-3)


def test_stress_is_volume_averaged_and_energy_summed():
    # two tets sharing a face, of volumes 1/6 and 2/6 (m^3) by hand
    x = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -2]], float)
    tets = np.array([[0, 1, 2, 3], [0, 2, 1, 4]])
    result = damage_measures(x, tets, x, [100.0, 400.0], [1.0, 0.5])
    assert result.mean_von_mises == pytest.approx((100 / 6 + 400 * 2 / 6) / (3 / 6))
    assert result.peak_von_mises == 400.0 and result.strain_energy == 1.5
    per_vertex = vertex_average(tets, [100.0, 400.0], [1 / 6, 2 / 6], 5)
    assert per_vertex[3] == pytest.approx(100.0) and per_vertex[4] == pytest.approx(400.0)
    assert per_vertex[0] == pytest.approx(300.0)  # (100 * 1 + 400 * 2) / 3


def test_a_rigid_motion_through_the_elastic_model_gives_no_stress_or_energy():
    from softgrasp.fem.neohookean import ElasticModel

    model = ElasticModel(BOX)
    moved = BOX.rest_positions @ rotation([1, 0, 1], 0.4).T + [0.1, 0, 0]
    result = measures(moved, model.von_mises(moved), model.tet_energies(moved))
    assert result.peak_von_mises < 1e-6 and result.strain_energy < 1e-15
    squeezed = BOX.rest_positions.copy()
    squeezed[:, 0] *= 0.95
    loaded = measures(squeezed, model.von_mises(squeezed), model.tet_energies(squeezed))
    assert loaded.peak_von_mises > 1e3 and loaded.strain_energy > 0


def test_columns_missing_fields_and_bad_input():
    assert set(DamageMeasures.missing().as_columns()) == set(DAMAGE_COLUMNS.values())
    assert all(math.isnan(v) for v in DamageMeasures.missing().as_columns().values())

    class NoFields:
        fields: dict = {}

        def __len__(self):
            return 3

    assert math.isnan(trajectory_damage(NoFields(), BOX.rest_positions, BOX.tets, 0)
                      .peak_von_mises)
    with pytest.raises(InvalidInputError, match="von_mises"):
        damage_measures(BOX.rest_positions, BOX.tets, BOX.rest_positions, [1.0], [1.0])
    bad = BOX.rest_positions.copy()
    bad[0, 0] = np.nan
    with pytest.raises(InvalidInputError, match="NaN"):
        measures(bad)
