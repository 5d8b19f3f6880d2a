"""Beam cross-sections and materials for the Timoshenko beam element.

Section axes are the element's local axes: ``x`` along the beam, ``y`` and ``z`` the principal axes of
the section.  ``Iy = ∫ z² dA`` resists bending in the x–z plane, ``Iz = ∫ y² dA`` bending in the x–y
plane.  Formulas and sources:

* areas and second moments: elementary (any strength-of-materials text);
* torsion constant of a circle and a tube: the polar moment ``J = π (D⁴ − d⁴)/32`` (exact);
  of a rectangle: the Saint-Venant series of Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed.,
  ch. 10 (torsion), ``J = a c³/3 · [1 − 192 c/(π⁵ a) Σ_{n odd} tanh(nπa/2c)/n⁵]`` with ``a ≥ c`` (0.1406 a⁴ for a square);
* shear coefficients ``κ`` (shear area ``κ A``): G. R. Cowper, "The shear coefficient in Timoshenko's
  beam theory", J. Appl. Mech. 33 (1966) 335–340:
  solid circle ``6(1+ν)/(7+6ν)``; tube ``6(1+ν)(1+m²)² / ((7+6ν)(1+m²)² + (20+12ν)m²)``, ``m = d/D``;
  rectangle ``10(1+ν)/(12+11ν)``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from chatterlab import _validation as v
from chatterlab.errors import ModelError

__all__ = ["Material", "Section"]


def _poisson(nu, name: str = "nu") -> float:
    x = float(nu)
    if not -1.0 < x <= 0.5:
        raise ModelError(f"{name}: Poisson's ratio must lie in (-1, 0.5], got {nu!r}")
    return x


@dataclass(frozen=True)
class Material:
    """An isotropic linear-elastic material.

    Parameters
    ----------
    E : float
        Young's modulus, Pa.
    rho : float
        Density, kg/m³.
    nu : float, optional
        Poisson's ratio; give ``nu`` or ``G`` (or both, if consistent with ``G = E / (2(1 + ν))``).
    G : float, optional
        Shear modulus, Pa.
    """

    E: float
    rho: float
    nu: float | None = None
    G: float | None = None

    def __post_init__(self) -> None:
        E = v.positive_scalar(self.E, "E", "Pa")
        rho = v.positive_scalar(self.rho, "rho", "kg/m³")
        if self.nu is None and self.G is None:
            raise ModelError("Material: give Poisson's ratio nu or the shear modulus G (Pa)")
        if self.G is None:
            nu = _poisson(self.nu)
            G = E / (2.0 * (1.0 + nu))
        else:
            G = v.positive_scalar(self.G, "G", "Pa")
            nu = _poisson(E / (2.0 * G) - 1.0, "nu (from E / (2 G) - 1)")
            if self.nu is not None and not math.isclose(nu, float(self.nu), rel_tol=1e-6, abs_tol=1e-9):
                raise ModelError(f"Material: nu = {self.nu} and G = {G:.6g} Pa disagree (G implies nu = {nu:.6g})")
        for name, value in (("E", E), ("rho", rho), ("nu", nu), ("G", G)):
            object.__setattr__(self, name, value)

    @classmethod
    def steel(cls) -> Material:
        """Structural steel: E = 210 GPa, ν = 0.3, ρ = 7850 kg/m³."""
        return cls(E=210e9, rho=7850.0, nu=0.3)


@dataclass(frozen=True)
class Section:
    """Constant properties of a beam cross-section.

    Parameters
    ----------
    area : float
        Cross-section area ``A``, m².
    Iy, Iz : float
        Second moments of area about the local y and z axes, m⁴.
    J : float
        Saint-Venant torsion constant, m⁴ (torsional stiffness ``G J``).
    shear_area_y, shear_area_z : float or None
        Effective shear areas ``κ A`` for shear along local y and z, m².  ``None`` (or ``math.inf``)
        means rigid in shear: the element is then the Euler–Bernoulli element (with rotary inertia).
    Ip : float or None
        Polar moment of area ``∫ (y² + z²) dA`` for the torsional rotary inertia ``ρ Ip``, m⁴;
        default ``Iy + Iz``.
    """

    area: float
    Iy: float
    Iz: float
    J: float
    shear_area_y: float | None = None
    shear_area_z: float | None = None
    Ip: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "area", v.positive_scalar(self.area, "area", "m²"))
        for name in ("Iy", "Iz", "J"):
            object.__setattr__(self, name, v.positive_scalar(getattr(self, name), name, "m⁴"))
        for name in ("shear_area_y", "shear_area_z"):
            value = getattr(self, name)
            if value is not None and value == math.inf:
                value = None  # an infinite shear area is rigid in shear: the Euler–Bernoulli limit
            object.__setattr__(self, name, None if value is None else v.positive_scalar(value, name, "m²"))
        Ip = self.Iy + self.Iz if self.Ip is None else v.positive_scalar(self.Ip, "Ip", "m⁴")
        object.__setattr__(self, "Ip", Ip)

    @classmethod
    def solid_circle(cls, diameter: float, *, nu: float) -> Section:
        """A solid circle of ``diameter`` (m); Cowper's κ needs the material's Poisson ratio ``nu``.

        Parameters
        ----------
        diameter : float
            Diameter, m.
        nu : float
            Poisson ratio of the material (dimensionless).
        """
        D = v.positive_scalar(diameter, "diameter", "m")
        kappa = 6.0 * (1.0 + _poisson(nu)) / (7.0 + 6.0 * nu)
        area = math.pi * D**2 / 4.0
        inertia = math.pi * D**4 / 64.0
        return cls(area, inertia, inertia, 2.0 * inertia, kappa * area, kappa * area, 2.0 * inertia)

    @classmethod
    def tube(cls, outer_diameter: float, inner_diameter: float, *, nu: float) -> Section:
        """A circular tube (outer and inner diameter, m; inner < outer) with Cowper's κ for ``nu``.

        Parameters
        ----------
        outer_diameter, inner_diameter : float
            Diameters, m (inner < outer).
        nu : float
            Poisson ratio of the material (dimensionless).
        """
        D = v.positive_scalar(outer_diameter, "outer_diameter", "m")
        d = v.nonnegative_scalar(inner_diameter, "inner_diameter", "m")
        if d >= D:
            raise ModelError(f"inner_diameter: must be smaller than outer_diameter = {D} m, got {d} m")
        nu = _poisson(nu)
        m2 = (d / D) ** 2
        kappa = 6.0 * (1.0 + nu) * (1.0 + m2) ** 2 / ((7.0 + 6.0 * nu) * (1.0 + m2) ** 2 + (20.0 + 12.0 * nu) * m2)
        area = math.pi * (D**2 - d**2) / 4.0
        inertia = math.pi * (D**4 - d**4) / 64.0
        return cls(area, inertia, inertia, 2.0 * inertia, kappa * area, kappa * area, 2.0 * inertia)

    @classmethod
    def rectangle(cls, width_y: float, height_z: float, *, nu: float) -> Section:
        """A solid rectangle, ``width_y`` along local y and ``height_z`` along local z (m), Cowper's κ.

        Parameters
        ----------
        width_y, height_z : float
            Sides along local y and z, m.
        nu : float
            Poisson ratio of the material (dimensionless).
        """
        b = v.positive_scalar(width_y, "width_y", "m")
        h = v.positive_scalar(height_z, "height_z", "m")
        kappa = 10.0 * (1.0 + _poisson(nu)) / (12.0 + 11.0 * nu)
        area = b * h
        return cls(area, b * h**3 / 12.0, h * b**3 / 12.0, _rectangle_torsion(b, h), kappa * area, kappa * area)

    def euler_bernoulli(self) -> Section:
        """The same section rigid in shear (shear areas ``None``): Euler–Bernoulli bending."""
        return dataclasses.replace(self, shear_area_y=None, shear_area_z=None)


def _rectangle_torsion(b: float, h: float) -> float:
    """Saint-Venant torsion constant of a ``b × h`` rectangle (Timoshenko & Goodier, ch. 10), m⁴."""
    a, c = max(b, h), min(b, h)
    series = 0.0
    n = 1
    while True:
        term = math.tanh(n * math.pi * a / (2.0 * c)) / n**5
        series += term
        if term < 1e-16 * series:
            break
        n += 2
    return a * c**3 / 3.0 * (1.0 - 192.0 * c / (math.pi**5 * a) * series)
