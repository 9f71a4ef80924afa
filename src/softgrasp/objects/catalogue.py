"""The ten built-in deformable test objects: solids built with gmsh's OpenCASCADE kernel.

In the spirit of Le et al.'s ten simulated objects (paper Fig. 3) and DefGraspSim's primitives.
Every object is graspable by the 80 mm parallel gripper (some width below 80 mm), sits in its
resting pose (z up, the lowest point on the platform plane below it) and has its origin at the
centre of mass of the tet mesh (uniform density), so the object frame is the one the simulator
and the metrics use.

Each object has four resolutions (``coarse`` ~400, ``medium`` ~1500, ``fine`` ~3000,
``timing`` ~5500 vertices); the per-object target edge lengths below were calibrated once with
``scripts/make_objects.py --calibrate`` and are part of the object's definition (changing one
changes the mesh, so bump :data:`GENERATOR_VERSION`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType


class Resolution(StrEnum):
    """Mesh resolutions of the built-in objects (about 400, 1500, 3000 and 5500 vertices; the
    values are the names in configurations, file names and result rows)."""

    COARSE = "coarse"
    MEDIUM = "medium"
    FINE = "fine"
    TIMING = "timing"


RESOLUTIONS: tuple[Resolution, ...] = tuple(Resolution)
"""Every resolution, coarsest first."""

TARGET_VERTICES = MappingProxyType({Resolution.COARSE: 400, Resolution.MEDIUM: 1500,
                                    Resolution.FINE: 3000, Resolution.TIMING: 5500})
"""Nominal vertex count of each resolution (the actual counts are within about 15 %)."""

GENERATOR_VERSION = 1
"""Bumped whenever a builder, a dimension or an edge length changes (invalidates the cache)."""


@dataclass(frozen=True)
class ObjectSpec:
    """Definition of one built-in object.

    Attributes:
        name: Stable name (``load_object(name)``).
        description: One line for people.
        dimensions: Nominal dimensions [m] by name (radius, height, ...).
        extent: Nominal bounding-box size (x, y, z) [m] in the resting pose.
        analytic_volume: Exact volume of the solid [m^3] (the tet mesh is inscribed, so a little
            smaller), or None where no closed form exists.
        grasp_width: The narrowest cross-section a parallel grasp spans [m] (tube, neck, side);
            below the gripper's 80 mm opening for every built-in object.
        edge_lengths: Target gmsh element size [m] of each resolution.
        build: Callback creating the solid with ``gmsh.model.occ`` (any placement; the mesh is
            re-centred on its centre of mass afterwards).
    """

    name: str
    description: str
    dimensions: Mapping[str, float]
    extent: tuple[float, float, float]
    analytic_volume: float | None
    grasp_width: float
    edge_lengths: Mapping[str, float]
    build: Callable[[object], None] = field(repr=False, compare=False)


def _sizes(coarse: float, medium: float, fine: float, timing: float) -> Mapping[str, float]:
    return MappingProxyType(dict(zip(RESOLUTIONS, (coarse, medium, fine, timing), strict=True)))


def _frozen(**values: float) -> Mapping[str, float]:
    return MappingProxyType(values)


# --- builders (gmsh.model.occ API; called inside an initialised gmsh session) ---------------

def _cylinder(radius: float, height: float) -> Callable[[object], None]:
    def build(occ) -> None:
        occ.addCylinder(0, 0, -height / 2, 0, 0, height, radius)
    return build


def _box(sx: float, sy: float, sz: float) -> Callable[[object], None]:
    def build(occ) -> None:
        occ.addBox(-sx / 2, -sy / 2, -sz / 2, sx, sy, sz)
    return build


def _sphere_flat_base(radius: float, cut: float) -> Callable[[object], None]:
    def build(occ) -> None:
        sphere = occ.addSphere(0, 0, 0, radius)
        slab = occ.addBox(-2 * radius, -2 * radius, -2 * radius, 4 * radius, 4 * radius,
                          radius + cut)   # everything below z = -radius + cut
        occ.cut([(3, sphere)], [(3, slab)])
    return build


def _ellipsoid(a: float, b: float, c: float) -> Callable[[object], None]:
    def build(occ) -> None:
        sphere = occ.addSphere(0, 0, 0, 1.0)
        occ.dilate([(3, sphere)], 0, 0, 0, a, b, c)
    return build


def _capsule(radius: float, length: float) -> Callable[[object], None]:
    def build(occ) -> None:
        body = occ.addCylinder(-length / 2, 0, 0, length, 0, 0, radius)
        left = occ.addSphere(-length / 2, 0, 0, radius)
        right = occ.addSphere(length / 2, 0, 0, radius)
        occ.fuse([(3, body)], [(3, left), (3, right)])
    return build


def _frustum(bottom_radius: float, top_radius: float, height: float) -> Callable[[object], None]:
    def build(occ) -> None:
        occ.addCone(0, 0, -height / 2, 0, 0, height, bottom_radius, top_radius)
    return build


def _torus(major: float, minor: float) -> Callable[[object], None]:
    def build(occ) -> None:
        occ.addTorus(0, 0, 0, major, minor)
    return build


def _banana(radius: float, bend_radius: float, angle: float) -> Callable[[object], None]:
    def build(occ) -> None:
        arc = occ.addTorus(0, 0, 0, bend_radius, radius, -1, angle)
        ends = []
        for t in (0.0, angle):
            center = (bend_radius * math.cos(t), bend_radius * math.sin(t), 0.0)
            sphere = occ.addSphere(*center, radius)
            # Turn the sphere's seam and poles away from the torus end face: OCC's union fails
            # when they coincide (BOPAlgo_AlertUnableToOrientTheShape).
            occ.rotate([(3, sphere)], *center, 1.0, 0.3, 0.2, 0.9)
            ends.append(sphere)
        fused, _ = occ.fuse([(3, arc)], [(3, tag) for tag in ends])
        # Lay the bend symmetric about the y axis, the long axis along x.
        occ.rotate(fused, 0, 0, 0, 0, 0, 1, -math.pi / 2 - angle / 2)
    return build


def _pear(bottom_radius: float, top_radius: float, distance: float, cut: float
          ) -> Callable[[object], None]:
    def build(occ) -> None:
        bottom = occ.addSphere(0, 0, 0, bottom_radius)
        top = occ.addSphere(0, 0, distance, top_radius)
        fused, _ = occ.fuse([(3, bottom)], [(3, top)])
        r = 2 * (bottom_radius + top_radius + distance)
        slab = occ.addBox(-r, -r, -bottom_radius - r, 2 * r, 2 * r, r + cut)
        occ.cut(fused, [(3, slab)])
    return build


# --- analytic volumes ------------------------------------------------------------------------

def _cap_volume(radius: float, height: float) -> float:
    return math.pi * height ** 2 * (3 * radius - height) / 3


def _lens_volume(r1: float, r2: float, d: float) -> float:
    """Volume of the intersection of two spheres (radii r1, r2) whose centres are d apart."""
    if d >= r1 + r2:
        return 0.0
    return (math.pi * (r1 + r2 - d) ** 2
            * (d * d + 2 * d * r2 - 3 * r2 * r2 + 2 * d * r1 + 6 * r1 * r2 - 3 * r1 * r1)
            / (12 * d))


def _sphere_volume(radius: float) -> float:
    return 4 / 3 * math.pi * radius ** 3


def _specs() -> tuple[ObjectSpec, ...]:
    pi = math.pi
    specs = []

    r, h = 0.025, 0.12
    specs.append(ObjectSpec(
        "tall_cylinder", "upright cylinder, 50 mm diameter, 120 mm tall (paper object 1)",
        _frozen(radius=r, height=h), (2 * r, 2 * r, h), pi * r * r * h,
        2 * r,
        _sizes(0.00991, 0.00570, 0.00432, 0.00341), _cylinder(r, h)))

    r, h = 0.035, 0.04
    specs.append(ObjectSpec(
        "short_cylinder", "short wide cylinder (puck), 70 mm diameter, 40 mm tall",
        _frozen(radius=r, height=h), (2 * r, 2 * r, h), pi * r * r * h,
        h,
        _sizes(0.00888, 0.00498, 0.00374, 0.00296), _cylinder(r, h)))

    sx, sy, sz = 0.05, 0.04, 0.07
    specs.append(ObjectSpec(
        "box", "rectangular block 50 x 40 x 70 mm, standing on its 50 x 40 face",
        _frozen(size_x=sx, size_y=sy, size_z=sz), (sx, sy, sz), sx * sy * sz,
        sy,
        _sizes(0.00899, 0.00490, 0.00369, 0.00290), _box(sx, sy, sz)))

    r, c = 0.035, 0.007
    specs.append(ObjectSpec(
        "sphere_flat_base", "sphere of 70 mm diameter with the bottom 7 mm cut flat "
        "(DefGraspSim's sphere_flat_base)",
        _frozen(radius=r, cut_height=c), (2 * r, 2 * r, 2 * r - c),
        _sphere_volume(r) - _cap_volume(r, c),
        2 * r - c,
        _sizes(0.00845, 0.00496, 0.00378, 0.00298), _sphere_flat_base(r, c)))

    a, b, cz = 0.045, 0.03, 0.025
    specs.append(ObjectSpec(
        "ellipsoid", "ellipsoid lying on its side, semi-axes 45 x 30 x 25 mm",
        _frozen(semi_axis_x=a, semi_axis_y=b, semi_axis_z=cz), (2 * a, 2 * b, 2 * cz),
        4 / 3 * pi * a * b * cz,
        2 * cz,
        _sizes(0.00791, 0.00462, 0.00353, 0.00279), _ellipsoid(a, b, cz)))

    r, length = 0.02, 0.08
    specs.append(ObjectSpec(
        "capsule", "capsule lying along x: 40 mm diameter, 80 mm cylinder, hemispherical ends",
        _frozen(radius=r, cylinder_length=length), (length + 2 * r, 2 * r, 2 * r),
        pi * r * r * length + _sphere_volume(r),
        2 * r,
        _sizes(0.00790, 0.00468, 0.00354, 0.00280), _capsule(r, length)))

    r1, r2, h = 0.035, 0.015, 0.08
    specs.append(ObjectSpec(
        "frustum", "cone frustum on its wide base: 70 mm bottom, 30 mm top diameter, 80 mm tall",
        _frozen(bottom_radius=r1, top_radius=r2, height=h), (2 * r1, 2 * r1, h),
        pi * h / 3 * (r1 * r1 + r1 * r2 + r2 * r2),
        2 * r2,
        _sizes(0.00879, 0.00501, 0.00383, 0.00301), _frustum(r1, r2, h)))

    # The fingertips reach 12.4 mm past the grasp centre, so a top-down pinch of the tube clears
    # the platform only if the tube is well over 25 mm tall; the inner finger (at full opening)
    # must fit the 44 mm hole.
    big, small = 0.04, 0.018
    specs.append(ObjectSpec(
        "torus", "ring (bagel) lying flat: 80 mm centre-line diameter, 36 mm tube diameter",
        _frozen(major_radius=big, minor_radius=small), (2 * (big + small), 2 * (big + small),
                                                        2 * small),
        2 * pi * pi * big * small * small,
        2 * small,
        _sizes(0.01016, 0.00589, 0.00450, 0.00358), _torus(big, small)))

    r, bend, angle = 0.016, 0.08, math.radians(100)
    chord = 2 * bend * math.sin(angle / 2)
    sagitta = bend * (1 - math.cos(angle / 2))
    specs.append(ObjectSpec(
        "banana", "bent cylinder lying flat: 32 mm diameter bent along a 100 deg arc of radius "
        "80 mm, rounded ends",
        _frozen(radius=r, bend_radius=bend, bend_angle_rad=angle),
        (chord + 2 * r, sagitta + 2 * r, 2 * r),
        pi * r * r * bend * angle + _sphere_volume(r),
        2 * r,
        _sizes(0.00823, 0.00473, 0.00357, 0.00282), _banana(r, bend, angle)))

    rb, rt, d, c = 0.032, 0.02, 0.04, 0.006
    specs.append(ObjectSpec(
        "pear", "non-convex pear: 64 mm sphere below a 40 mm sphere (centres 40 mm apart), "
        "bottom 6 mm cut flat",
        _frozen(bottom_radius=rb, top_radius=rt, center_distance=d, cut_height=c),
        (2 * rb, 2 * rb, d + rt + rb - c),
        _sphere_volume(rb) + _sphere_volume(rt) - _lens_volume(rb, rt, d) - _cap_volume(rb, c),
        2 * rt,
        _sizes(0.00836, 0.00487, 0.00374, 0.00294), _pear(rb, rt, d, c)))
    return tuple(specs)


OBJECTS: Mapping[str, ObjectSpec] = MappingProxyType({spec.name: spec for spec in _specs()})
"""The built-in objects by stable name, in catalogue order."""
