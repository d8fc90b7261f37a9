"""The rod's physics: material, geometry and integration constants, in one typed place.

The defaults are the values documented in ``docs/physics.md``; ``config.yaml``'s ``env.physics``
overrides them through :func:`~softarm.config.fields.from_mapping`, and every field's sane
:class:`~softarm.config.fields.Range` is checked when the dataclass is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from softarm.config.fields import Range, check_ranges
from softarm.config.names import MAX_ELEMENTS, N_ELEMENTS


@dataclass(frozen=True)
class PhysicsParams:
    """Material, geometry and integration constants of the rod (SI units).

    The rod lies along +x from the origin at rest, clamped at the base; gravity is off
    (a neutrally buoyant, octopus-like arm), so the rest shape is straight.
    """

    length: float = 1.0
    """Rest length L of the rod [m]; in (0, 100]."""
    radius: float = 0.05
    """Uniform cross-section radius [m]; in (0, 10]."""
    density: float = 1000.0
    """Mass density [kg/m^3] (water-like silicone); in (0, 1e5]."""
    youngs_modulus: float = 1.0e6
    """Young's modulus E [Pa]; in (0, 1e13]."""
    shear_modulus: float = 1.0e6 / 3.0
    """Shear modulus G [Pa]; E / (2 (1 + nu)) with Poisson ratio nu = 0.5 (incompressible); in (0, 1e13]."""
    damping: float = 4.0
    """Uniform analytical linear damping constant [1/s] on linear and angular velocities; in [0, 1e6]."""
    gravity: float = 0.0
    """Gravitational acceleration along -z [m/s^2]; 0 disables gravity; in [-1000, 1000]."""
    dt: float = 5.0e-4
    """Integration time step [s]; chosen by the convergence study in docs/physics.md; in (0, 1], and
    at most MAX_SUBSTEPS of them per control step."""
    n_elements: int = N_ELEMENTS
    """Elements of the rod (n_elements + 1 nodes; the paper's 12); at least the n of every cell, and a
    finer rod needs a smaller dt (docs/physics.md, spatial convergence); in 1..1000."""

    RANGES: ClassVar[dict[str, Range]] = {
        "length": Range(0, 100, open_low=True),
        "radius": Range(0, 10, open_low=True),
        "density": Range(0, 1e5, open_low=True),
        "youngs_modulus": Range(0, 1e13, open_low=True),
        "shear_modulus": Range(0, 1e13, open_low=True),
        "damping": Range(0, 1e6),
        "gravity": Range(-1e3, 1e3),
        "dt": Range(0, 1, open_low=True),
        "n_elements": Range(1, MAX_ELEMENTS),
    }

    def __post_init__(self) -> None:
        check_ranges(self, "physics")
