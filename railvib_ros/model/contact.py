"""Hertzian wheel-rail normal contact (paper eqs. 16-17), linearised and nonlinear."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railvib_ros.model.parameters import VehicleParameters

__all__ = ['HertzContact', 'ZHAI_CONICAL_G']

ZHAI_CONICAL_G = 4.57e-8
"""Zhai's contact constant of a conical tread at R = 1 m (m/N^{2/3}): G = 4.57·R^{-0.149}·1e-8."""


@dataclass(frozen=True)
class HertzContact:
    """Hertz law P = C_H·δ^{3/2} (δ > 0 compression, m; P in N), and its static point.

    Attributes:
        coefficient_n_per_m1_5: C_H; ``hertz_coefficient: paper``: paper eq. 17a,
            (2/3)·E/(1-μ)·(r_w·r_r)^{1/4} (1.189e11 N/m^1.5 for the presets); ``zhai``: G^{-3/2}
            with Zhai's empirical G = 4.57·R^{-0.149}·1e-8 m/N^{2/3} of a conical tread (R the
            wheel radius, m; W. Zhai, "Vehicle-Track Coupled Dynamics: Theory and
            Applications", Springer 2020, ch. 2), 8.6e10 N/m^1.5 on R = 0.45 m: k_H is 20 %
            lower than the paper's and P1, ∝ √k_H, 10 % lower.
        static_load_n: P0 per wheel, paper eq. 16: (Mc/8 + Mt/4 + Mw/2 + Mtan)·g.
    """

    coefficient_n_per_m1_5: float
    static_load_n: float

    @classmethod
    def from_parameters(cls, params: VehicleParameters) -> HertzContact:
        """Build the contact of ``params`` from paper eq. 16 and its ``hertz_coefficient``."""
        if params.hertz_coefficient == 'zhai':
            coefficient = (ZHAI_CONICAL_G * params.wheel_radius_m ** -0.149) ** -1.5
        else:
            coefficient = (2.0 / 3.0) * params.youngs_modulus_pa / (
                1.0 - params.poisson_ratio) * (
                params.wheel_radius_m * params.rail_head_radius_m) ** 0.25
        static_load = (0.125 * params.car_mass_kg + 0.25 * params.bogie_mass_kg
                       + 0.5 * params.wheelset_mass_kg + params.hub_mass_kg
                       ) * params.gravity_m_per_s2
        return cls(coefficient_n_per_m1_5=coefficient, static_load_n=static_load)

    @property
    def static_compression_m(self) -> float:
        """δ0 = (P0/C_H)^{2/3}, the contact compression under the static load."""
        return (self.static_load_n / self.coefficient_n_per_m1_5) ** (2.0 / 3.0)

    @property
    def tangent_stiffness_n_per_m(self) -> float:
        """k_H = dP/dδ at P0 = 1.5·C_H^{2/3}·P0^{1/3} (the paper's linearisation)."""
        return 1.5 * self.coefficient_n_per_m1_5 ** (2.0 / 3.0) * self.static_load_n ** (1 / 3)

    @property
    def secant_stiffness_n_per_m(self) -> float:
        """P0/δ0: the linear spring that carries P0 at exactly the Hertz compression δ0."""
        return self.static_load_n / self.static_compression_m

    def force_n(self, compression_m: np.ndarray) -> np.ndarray:
        """Return P(δ) = C_H·max(δ, 0)^{3/2} in N for an array of compressions in m."""
        positive = np.maximum(compression_m, 0.0)
        return self.coefficient_n_per_m1_5 * positive * np.sqrt(positive)

    def force_and_slope(self, compression_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return P(δ) in N and dP/dδ in N/m (0 where the wheel has left the rail)."""
        positive = np.maximum(compression_m, 0.0)
        root = np.sqrt(positive)
        return (self.coefficient_n_per_m1_5 * positive * root,
                1.5 * self.coefficient_n_per_m1_5 * root)
