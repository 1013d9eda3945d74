"""The vehicle at rest on a rail, and the accelerations of a given motion (no time stepping).

The equations of motion about the static equilibrium on a level rail are
M q̈ + C q̇ + K_s q = Sᵀ(P(r, S q) − P0), P the contact law (linear, or Hertz's nonlinear one
of the compression δ0 + r − S q), S the selection of the hubs over the rail masses under them.
"""
from __future__ import annotations

import numpy as np

from railvib_ros.errors import ConvergenceError
from railvib_ros.model.assembly import SystemMatrices
from railvib_ros.model.parameters import ContactModel

__all__ = ['contact_force_n', 'equilibrium_acceleration', 'rest_on_rail']


def contact_force_n(matrices: SystemMatrices, contact_model: ContactModel, rail_m: np.ndarray,
                    hub_over_rail_m: np.ndarray) -> np.ndarray:
    """The total contact forces P (N) of the hubs ``hub_over_rail_m`` above the rail ``rail_m``
    (both from the static equilibrium on a level rail)."""
    contact = matrices.contact
    if contact_model is ContactModel.LINEAR:
        return contact.static_load_n + contact.tangent_stiffness_n_per_m * (
            rail_m - hub_over_rail_m)
    return contact.force_n(contact.static_compression_m + rail_m - hub_over_rail_m)


def equilibrium_acceleration(matrices: SystemMatrices, contact_model: ContactModel,
                             displacement: np.ndarray, velocity: np.ndarray,
                             rail_m: np.ndarray) -> np.ndarray:
    """q̈ = M⁻¹(Sᵀ(P − P0) − K_s q − C q̇) of the motion (q, q̇) on the rail ``rail_m``."""
    force = contact_force_n(matrices, contact_model, rail_m,
                            matrices.contact_selection @ displacement)
    load = matrices.contact_selection.T @ (force - matrices.contact.static_load_n)
    return (load - matrices.suspension_stiffness @ displacement
            - matrices.damping @ velocity) / np.diag(matrices.mass)


def rest_on_rail(matrices: SystemMatrices, contact_model: ContactModel,
                 rail_heights_m: np.ndarray, *, tolerance_m: float = 1e-14,
                 max_iterations: int = 50) -> np.ndarray:
    """The displacements q of static equilibrium on the rail heights (8, m).

    Solves K_s q = Sᵀ(P(r, S q) − P0) by Newton's method (one iteration for linear contact)
    until a correction is below ``tolerance_m``.

    Raises:
        ConvergenceError: if Newton does not converge in ``max_iterations``.
    """
    m = matrices
    rail = np.asarray(rail_heights_m, dtype=float)
    static_load = m.contact.static_load_n
    q = np.zeros(m.dof_count)
    for _ in range(max_iterations):
        hub = m.contact_selection @ q     # the hub over the rail mass under it
        if contact_model is ContactModel.LINEAR:
            force = contact_force_n(m, contact_model, rail, hub)
            slope = np.full(len(hub), m.contact.tangent_stiffness_n_per_m)
        else:
            force, slope = m.contact.force_and_slope(m.contact.static_compression_m + rail - hub)
        residual = m.suspension_stiffness @ q - m.contact_selection.T @ (force - static_load)
        jacobian = m.suspension_stiffness + m.contact_selection.T @ (
            slope[:, None] * m.contact_selection)
        correction = np.linalg.solve(jacobian, residual)
        q -= correction
        if np.max(np.abs(correction)) < tolerance_m:
            return q
    raise ConvergenceError(f'rest on rail: Newton did not converge in {max_iterations} '
                           f'iterations')
