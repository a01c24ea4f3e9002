"""The physical cup and milk pitcher: the latte model's vessels (:class:`~lattebot.latte.pitcher.Cup`,
:class:`~lattebot.latte.pitcher.Pitcher`) with walls, handles and materials, in metres and kg/m^3.

The workcell builds its props from these, and the scenario checks table layouts against them, so
both use one geometry, and it is the pour model's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lattebot.errors import InputError
from lattebot.latte.pitcher import Cup, Pitcher

#: Densities (kg/m^3).
PORCELAIN_DENSITY = 2400.0
STEEL_DENSITY = 7900.0
#: The liquids' densities (kg/m^3): steamed milk, espresso.
MILK_DENSITY = 1030.0
COFFEE_DENSITY = 1000.0


_LATTE_CUP = Cup()  # the latte layer's cup: the one geometry both layers use


@dataclass(frozen=True)
class CupGeometry:
    """A porcelain latte cup (m): a conical frustum whose inner bottom radius, rim radius and depth are
    the latte model's (``lattebot.latte.pitcher.Cup``, 255 ml to the brim), a ``wall`` thick (normal to
    the wall) and standing on a ``bottom`` thick disc, with a handle bar on +x. The cup frame's origin
    is the centre of its outer bottom, on the table."""

    inner_bottom_radius: float = _LATTE_CUP.bottom_radius
    inner_rim_radius: float = _LATTE_CUP.rim_radius
    depth: float = _LATTE_CUP.depth
    wall: float = 0.004
    bottom: float = 0.005
    nominal_ml: float = 240.0
    density: float = PORCELAIN_DENSITY
    #: Thickness of the handle across the cup's tangent (m): what the gripper closes on.
    handle_width: float = 0.008

    def __post_init__(self) -> None:
        for name in ("inner_bottom_radius", "inner_rim_radius", "depth", "wall", "bottom", "density",
                     "handle_width"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"cup geometry {name} must be a positive number, got {v!r}")
        if self.inner_rim_radius < self.inner_bottom_radius:
            raise InputError("the cup's rim radius must be at least its bottom radius")

    def latte_cup(self) -> Cup:
        """The latte model's cup with these inner dimensions (levels, volumes)."""
        return Cup(bottom_radius=self.inner_bottom_radius, rim_radius=self.inner_rim_radius, depth=self.depth)

    @property
    def height(self) -> float:
        """Height of the rim above the table (m): bottom plus inner depth."""
        return self.bottom + self.depth

    @property
    def lean(self) -> float:
        """Angle of the wall from vertical (rad)."""
        return math.atan2(self.inner_rim_radius - self.inner_bottom_radius, self.depth)

    def outer_radius_at(self, z: float) -> float:
        """Radius (m) of the wall's outer surface at height ``z`` above the table."""
        k = (self.inner_rim_radius - self.inner_bottom_radius) / self.depth
        return self.inner_bottom_radius + k * (z - self.bottom) + self.wall / math.cos(self.lean)

    @property
    def rim_outer_radius(self) -> float:
        """Outer radius at the rim (m): the outer edge of the wall's top face, what the overhead
        camera sees as the rim."""
        return self.inner_rim_radius + self.wall * math.cos(self.lean)

    @property
    def outer_radius(self) -> float:
        """The cup's largest radius (m, the rim's outer radius): for clearances."""
        return self.rim_outer_radius

    @property
    def bottom_outer_radius(self) -> float:
        """Radius of the bottom disc (m)."""
        return self.inner_bottom_radius + self.wall

    @property
    def handle_offset(self) -> float:
        """Distance (m) from the cup axis to the centre of the handle bar (on +x): 20 mm beyond the
        rim, so a gripper closing on the bar clears the rim."""
        return self.rim_outer_radius + 0.020

    @property
    def handle_top(self) -> float:
        """Height of the handle's top above the table (m): 10 mm below the rim."""
        return self.height - 0.010

    @property
    def handle_height(self) -> float:
        """Height of the handle bar's centre (the ``cup_handle`` site) above the table (m)."""
        return self.handle_top - 0.020


_POUR_MODEL = Pitcher()  # the latte layer's pitcher: the one geometry both layers use


@dataclass(frozen=True)
class PitcherGeometry:
    """A stainless-steel 350 ml milk pitcher (m). Radius and height to the spout lip are the pour
    model's (``lattebot.latte.pitcher.Pitcher``), so the flow the sim pours is the flow it predicts."""

    inner_radius: float = _POUR_MODEL.radius
    wall: float = 0.0006
    height: float = _POUR_MODEL.height
    bottom: float = 0.0012
    nominal_ml: float = 350.0
    density: float = STEEL_DENSITY

    @property
    def outer_radius(self) -> float:
        return self.inner_radius + self.wall

    @property
    def handle_offset(self) -> float:
        """Distance (m) from the pitcher axis to the handle bar (on -x)."""
        return self.outer_radius + 0.040
