"""softgrasp.objects: the ten built-in deformable test objects, at four resolutions.

>>> from softgrasp.objects import list_objects, load_object
>>> list_objects()[:3]
('tall_cylinder', 'short_cylinder', 'box')

Meshes are generated on demand with gmsh (OpenCASCADE kernel; deterministic: one thread, fixed
seed) and cached as compressed ``.npz`` files, so the package ships no mesh data. The coarse
resolution takes about 0.2 s to generate; the timing resolution a few seconds. The cache folder
is ``$SOFTGRASP_CACHE/objects`` if ``SOFTGRASP_CACHE`` is set, else
``$XDG_CACHE_HOME/softgrasp/objects`` (``~/.cache/softgrasp/objects``). Its file names carry a
hash of the generator version, the gmsh version, the dimensions and the edge length, so a change
of any regenerates the mesh; delete the folder to
free the space. An unwritable cache folder only costs the regeneration.

Every mesh is re-centred so that its centre of mass (uniform density) is the origin, z up, in
its resting pose; its lowest vertex is the platform height.

The tet meshes are inscribed in the curved solids, so they lose a little volume: within 5 % of
the analytic volume at the coarse resolution and within 2 % at the others (see the table printed
by ``scripts/make_objects.py``).
"""

from __future__ import annotations

import hashlib
import math
import os
import threading
import warnings
from pathlib import Path
from types import MappingProxyType

import numpy as np

from softgrasp._files import atomic_path
from softgrasp.errors import InvalidInputError, InvalidMeshError, MeshQualityWarning
from softgrasp.geometry.mesh import TetMesh
from softgrasp.objects.catalogue import (
    GENERATOR_VERSION,
    OBJECTS,
    RESOLUTIONS,
    TARGET_VERTICES,
    ObjectSpec,
    Resolution,
)

__all__ = [
    "BUILTIN_PREFIX",
    "EXTRA_OBJECTS",
    "OBJECTS",
    "RESOLUTIONS",
    "TARGET_VERTICES",
    "ObjectSpec",
    "Resolution",
    "builtin_names",
    "cache_dir",
    "generate_object",
    "list_objects",
    "load_builtin",
    "load_object",
    "object_spec",
    "resolve_builtin",
]

QUALITY_MIN_DIHEDRAL_DEG = 8.0
"""Every built-in mesh must have all dihedral angles above this [deg] (checked on generation)."""
QUALITY_MIN_RADIUS_RATIO = 0.12
"""... and every radius ratio 3 r_in / r_circ above this."""

_MEMO: dict[tuple[str, str], TetMesh] = {}
_MEMO_LOCK = threading.Lock()


BUILTIN_PREFIX = "builtin:"
"""Optional prefix of a built-in name on the command line (``builtin:box`` = ``box``)."""

EXTRA_OBJECTS = MappingProxyType({
    "cylinder": ("upright cylinder, 60 mm diameter, 100 mm tall, 10 mm elements (one size; the "
                 "quick squeeze and shake example)", math.pi * 0.03**2 * 0.10),
})
"""Built-in objects outside the ten-object catalogue (not in :func:`list_objects`, so the
experiments' "all objects" stays the ten): name -> (description, analytic volume [m^3])."""


def list_objects() -> tuple[str, ...]:
    """Stable names of the ten catalogue objects, in catalogue order."""
    return tuple(OBJECTS)


def builtin_names() -> tuple[str, ...]:
    """Every built-in name a command accepts: the catalogue, then :data:`EXTRA_OBJECTS`."""
    return tuple(OBJECTS) + tuple(EXTRA_OBJECTS)


def resolve_builtin(text: str) -> str | None:
    """The built-in name ``text`` means (``box`` or ``builtin:box``), or None.

    A name with the prefix must exist (else :class:`InvalidInputError` listing the names); a bare
    name that is not built in is None (it may be a file).
    """
    name = text.removeprefix(BUILTIN_PREFIX)
    if name in OBJECTS or name in EXTRA_OBJECTS:
        return name
    if text.startswith(BUILTIN_PREFIX):
        raise InvalidInputError(f"unknown built-in object {text!r}; built-in objects are "
                                f"{', '.join(builtin_names())} (`softgrasp objects` lists them)")
    return None


def load_builtin(name: str, resolution: str = "coarse") -> TetMesh:
    """A built-in object by any name of :func:`builtin_names` (the extras have one size)."""
    if name == "cylinder":
        from softgrasp.geometry.primitives import cylinder_tet_mesh

        return cylinder_tet_mesh(0.03, 0.10, edge_length=0.01)
    return load_object(name, resolution)


def object_spec(name: str) -> ObjectSpec:
    """The :class:`ObjectSpec` of ``name``.

    Raises:
        InvalidInputError: unknown name (the message lists the valid ones).
    """
    try:
        return OBJECTS[name]
    except KeyError:
        raise InvalidInputError(f"unknown object {name!r}; built-in objects are "
                                f"{', '.join(OBJECTS)} (`softgrasp objects` lists them)") from None


def _check_resolution(resolution: str) -> str:
    if resolution not in RESOLUTIONS:
        raise InvalidInputError(f"unknown resolution {resolution!r}; expected one of "
                                f"{', '.join(RESOLUTIONS)}")
    return resolution


def cache_dir() -> Path:
    """Folder of the cached object meshes (see the module docstring)."""
    root = os.environ.get("SOFTGRASP_CACHE")
    if root:
        return Path(root).expanduser() / "objects"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path("~/.cache").expanduser())
    return Path(xdg) / "softgrasp" / "objects"


def _cache_path(name: str, resolution: str) -> Path:
    from softgrasp.objects._gmsh import gmsh_version

    spec = OBJECTS[name]
    definition = repr((GENERATOR_VERSION, gmsh_version(), sorted(spec.dimensions.items()),
                       spec.edge_lengths[resolution]))
    digest = hashlib.sha256(definition.encode()).hexdigest()[:12]
    return cache_dir() / f"{name}-{resolution}-{digest}.npz"


def generate_object(name: str, resolution: str = "coarse") -> TetMesh:
    """Mesh ``name`` at ``resolution`` with gmsh, re-centred on its centre of mass (no cache).

    Raises:
        InvalidInputError: unknown name or resolution.
        InvalidMeshError: gmsh failed, or the mesh breaks the quality thresholds
            (:data:`QUALITY_MIN_DIHEDRAL_DEG`, :data:`QUALITY_MIN_RADIUS_RATIO`).
    """
    from softgrasp.geometry.quality import tet_dihedral_angles, tet_radius_ratios
    from softgrasp.objects._gmsh import mesh_occ_solid

    spec = object_spec(name)
    _check_resolution(resolution)
    mesh = mesh_occ_solid(spec.build, edge_length=spec.edge_lengths[resolution],
                          name=f"{name}-{resolution}")
    mesh = mesh.translated(-mesh.center_of_mass())
    min_dihedral = float(np.degrees(tet_dihedral_angles(mesh.rest_positions, mesh.tets)).min())
    min_ratio = float(tet_radius_ratios(mesh.rest_positions, mesh.tets).min())
    if min_dihedral < QUALITY_MIN_DIHEDRAL_DEG or min_ratio < QUALITY_MIN_RADIUS_RATIO:
        raise InvalidMeshError(
            f"{name} ({resolution}): mesh quality below the built-in thresholds (min dihedral "
            f"{min_dihedral:.2f} deg, need >= {QUALITY_MIN_DIHEDRAL_DEG:g}; min radius ratio "
            f"{min_ratio:.3f}, need >= {QUALITY_MIN_RADIUS_RATIO:g}); this gmsh version meshes "
            f"differently: report it, or use another resolution")
    return mesh


def load_object(name: str, resolution: str = "coarse", *, cache: bool = True) -> TetMesh:
    """The tet mesh of a built-in object (from memory, the disk cache, or freshly generated).

    Args:
        name: A name from :func:`list_objects`.
        resolution: ``"coarse"`` (~400 vertices), ``"medium"`` (~1500), ``"fine"`` (~3000) or
            ``"timing"`` (~5500).
        cache: Read and write the disk cache (:func:`cache_dir`).

    Returns:
        The mesh in the object frame: origin at the centre of mass, z up, resting pose [m].

    Raises:
        InvalidInputError: unknown name or resolution.
        InvalidMeshError: see :func:`generate_object`.
    """
    object_spec(name)
    _check_resolution(resolution)
    key = (name, resolution)
    with _MEMO_LOCK:
        if key in _MEMO:
            return _MEMO[key]
    mesh = _read_cache(name, resolution) if cache else None
    if mesh is None:
        mesh = generate_object(name, resolution)
        if cache:
            _write_cache(name, resolution, mesh)
    with _MEMO_LOCK:
        _MEMO.setdefault(key, mesh)
        return _MEMO[key]


def _read_cache(name: str, resolution: str) -> TetMesh | None:
    path = _cache_path(name, resolution)
    if not path.is_file():
        return None
    try:
        with np.load(path) as data:
            return TetMesh(data["rest_positions"], data["tets"])
    except (OSError, KeyError, ValueError, InvalidMeshError) as error:
        warnings.warn(f"ignoring the unreadable cached mesh {path} ({error}); regenerating it",
                      MeshQualityWarning, stacklevel=3)
        return None


def _write_cache(name: str, resolution: str, mesh: TetMesh) -> None:
    path = _cache_path(name, resolution)
    try:
        with atomic_path(path) as temporary, open(temporary, "wb") as handle:
            np.savez_compressed(handle, rest_positions=mesh.rest_positions, tets=mesh.tets)
    except OSError:
        pass  # a read-only cache only costs regeneration next time
