"""Degrees of freedom, force elements and assembly of M, K, C for the 25-DOF vehicle.

Coordinates are small displacements, vertical ones positive upwards (m), rotations in rad:
pitch positive nose-up (a point at longitudinal position x, forward positive, rises by x·φ),
roll positive left side up (a point at lateral position y, left positive, rises by y·θ).
Axles are numbered from the front; bogie 1 carries axles 1-2.

With a track support (:class:`~railvib_ros.model.parameters.TrackSupport`) the track's lumped
masses under the 8 wheels follow the vehicle's 25 DOFs, layer by layer from the rail down
(``rail_axle1_left_bounce`` … for a layer named ``rail``), and the contact acts between each
hub and the rail mass under it; the vehicle's DOFs keep their indices.

Every force element is a linear spring and viscous damper whose deflection is g·q for a row
vector g over the DOFs q; it contributes k·gᵀg to K and c·gᵀg to C. M, K and C are therefore
symmetric and K, C positive semi-definite by construction.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from railvib_ros.model.contact import HertzContact
from railvib_ros.model.parameters import VehicleParameters
from railvib_ros.model.wheels import AXLE_COUNT, SIDES, WHEEL_NAMES

__all__ = ['assemble', 'AXLE_COUNT', 'axle_offsets_m', 'DOF_COUNT', 'DOF_INDEX',
           'DOF_NAMES', 'dof_names', 'dominant_dof', 'Element', 'ElementKind', 'elements',
           'HUB_DOFS', 'mass_matrix', 'modal_frequencies_hz', 'SIDES', 'static_equilibrium',
           'StaticEquilibrium', 'SystemMatrices', 'WHEEL_NAMES']

DOF_NAMES: tuple[str, ...] = (
    ('car_bounce', 'car_pitch', 'car_roll')
    + tuple(f'bogie{i}_{m}' for i in (1, 2) for m in ('bounce', 'pitch', 'roll'))
    + tuple(f'wheelset{j}_{m}' for j in range(1, 5) for m in ('bounce', 'roll'))
    + tuple(f'hub_{wheel}_bounce' for wheel in WHEEL_NAMES))
DOF_COUNT = len(DOF_NAMES)   # the vehicle's; a track support adds its own after them
DOF_INDEX = {name: index for index, name in enumerate(DOF_NAMES)}
HUB_DOFS = np.array([DOF_INDEX[f'hub_{wheel}_bounce'] for wheel in WHEEL_NAMES])


def dof_names(params: VehicleParameters) -> tuple[str, ...]:
    """The DOFs of ``params``' system: the vehicle's 25, then its track support's."""
    layers = params.track_support.layers if params.track_support else ()
    return DOF_NAMES + tuple(f'{layer.name}_{wheel}_bounce'
                             for layer in layers for wheel in WHEEL_NAMES)


class ElementKind(str, enum.Enum):
    """The suspension level a force element belongs to."""

    SECONDARY = 'secondary'
    PRIMARY = 'primary'
    ELASTIC_LAYER = 'elastic_layer'
    TRACK = 'track'


@dataclass(frozen=True)
class Element:
    """A spring-damper between an upper and a lower attachment point.

    ``gradient`` maps DOF displacements to the element's extension (upper minus lower
    point displacement, m); compression under gravity is therefore ``-gradient @ q``.
    """

    name: str
    kind: ElementKind
    gradient: np.ndarray
    stiffness_n_per_m: float
    damping_n_s_per_m: float


def axle_offsets_m(params: VehicleParameters) -> np.ndarray:
    """Longitudinal positions of axles 1-4 from the car centre (m, forward positive)."""
    l1, l2 = params.axle_half_spacing_m, params.bogie_half_spacing_m
    return np.array([l2 + l1, l2 - l1, -l2 + l1, -l2 - l1])


def elements(params: VehicleParameters) -> list[Element]:
    """Return the 20 suspension elements (4 secondary, 8 primary, 8 elastic layers), then the
    track support's: under each wheel, one below each of its layers."""
    names = dof_names(params)
    index = {name: number for number, name in enumerate(names)}

    def _point(dofs: dict[str, float]) -> np.ndarray:
        row = np.zeros(len(names))
        for name, coefficient in dofs.items():
            row[index[name]] += coefficient
        return row

    result: list[Element] = []
    lateral = {'left': 1.0, 'right': -1.0}
    pivot_x = {1: params.bogie_half_spacing_m, 2: -params.bogie_half_spacing_m}
    for bogie in (1, 2):
        for side in SIDES:
            y = lateral[side] * params.secondary_lateral_arm_m
            upper = _point({'car_bounce': 1.0, 'car_pitch': pivot_x[bogie], 'car_roll': y})
            lower = _point({f'bogie{bogie}_bounce': 1.0, f'bogie{bogie}_roll': y})
            result.append(Element(f'secondary_bogie{bogie}_{side}', ElementKind.SECONDARY,
                                  upper - lower, params.secondary_stiffness_n_per_m,
                                  params.secondary_damping_n_s_per_m))
    for axle in range(1, AXLE_COUNT + 1):
        bogie = 1 if axle <= 2 else 2
        x = params.axle_half_spacing_m if axle % 2 == 1 else -params.axle_half_spacing_m
        for side in SIDES:
            y = lateral[side] * params.primary_lateral_arm_m
            upper = _point({f'bogie{bogie}_bounce': 1.0, f'bogie{bogie}_pitch': x,
                            f'bogie{bogie}_roll': y})
            lower = _point({f'wheelset{axle}_bounce': 1.0, f'wheelset{axle}_roll': y})
            result.append(Element(f'primary_axle{axle}_{side}', ElementKind.PRIMARY,
                                  upper - lower, params.primary_stiffness_n_per_m,
                                  params.primary_damping_n_s_per_m))
    for axle in range(1, AXLE_COUNT + 1):
        for side in SIDES:
            y = lateral[side] * params.wheel_lateral_arm_m
            upper = _point({f'wheelset{axle}_bounce': 1.0, f'wheelset{axle}_roll': y})
            lower = _point({f'hub_axle{axle}_{side}_bounce': 1.0})
            result.append(Element(f'elastic_layer_axle{axle}_{side}', ElementKind.ELASTIC_LAYER,
                                  upper - lower, params.elastic_layer_stiffness_n_per_m,
                                  params.elastic_layer_damping_n_s_per_m))
    layers = params.track_support.layers if params.track_support else ()
    for number, layer in enumerate(layers):
        for wheel in WHEEL_NAMES:
            below = ({f'{layers[number + 1].name}_{wheel}_bounce': 1.0}
                     if number + 1 < len(layers) else {})    # the last layer on the ground
            result.append(Element(f'under_{layer.name}_{wheel}', ElementKind.TRACK,
                                  _point({f'{layer.name}_{wheel}_bounce': 1.0}) - _point(below),
                                  layer.stiffness_n_per_m, layer.damping_n_s_per_m))
    return result


def mass_matrix(params: VehicleParameters) -> np.ndarray:
    """Diagonal mass matrix (kg, kg·m²) over :func:`dof_names`."""
    per_body = {
        'car': (params.car_mass_kg, params.car_pitch_inertia_kg_m2, params.car_roll_inertia_kg_m2),
        'bogie': (params.bogie_mass_kg, params.bogie_pitch_inertia_kg_m2,
                  params.bogie_roll_inertia_kg_m2),
        'wheelset': (params.wheelset_mass_kg, None, params.wheelset_roll_inertia_kg_m2),
        'hub': (params.hub_mass_kg, None, None),
    }
    motion = {'bounce': 0, 'pitch': 1, 'roll': 2}
    diagonal = []
    for name in DOF_NAMES:
        body = name.split('_')[0].rstrip('1234')
        diagonal.append(per_body[body][motion[name.rsplit('_', 1)[1]]])
    layers = params.track_support.layers if params.track_support else ()
    diagonal += [layer.mass_kg for layer in layers for _ in WHEEL_NAMES]
    return np.diag(np.array(diagonal, dtype=float))


@dataclass(frozen=True)
class SystemMatrices:
    """The assembled linear model in deviation coordinates about static equilibrium.

    The equations of motion are M q̈ + C q̇ + K_s q = Sᵀ (P − P0), with S (8×n) taking each hub
    DOF minus the rail mass under it (the hub alone on a rigid track) and P the contact forces.
    With linear contact P − P0 = k_H (r − S q), so the total stiffness is K = K_s + k_H SᵀS.
    """

    mass: np.ndarray
    suspension_stiffness: np.ndarray
    damping: np.ndarray
    contact_selection: np.ndarray
    contact: HertzContact
    dof_names: tuple[str, ...] = DOF_NAMES

    @property
    def dof_count(self) -> int:
        """n: the DOFs of the system (25, more with a track support)."""
        return len(self.dof_names)

    @property
    def stiffness(self) -> np.ndarray:
        """K = K_s + k_H·SᵀS: suspension plus linearised contact springs to the rail (N/m)."""
        selection = self.contact_selection
        return (self.suspension_stiffness
                + self.contact.tangent_stiffness_n_per_m * selection.T @ selection)


def assemble(params: VehicleParameters) -> SystemMatrices:
    """Assemble M, K_s, C from :func:`elements` and the contact of ``params``."""
    names = dof_names(params)
    stiffness = np.zeros((len(names), len(names)))
    damping = np.zeros((len(names), len(names)))
    for element in elements(params):
        outer = np.outer(element.gradient, element.gradient)
        stiffness += element.stiffness_n_per_m * outer
        damping += element.damping_n_s_per_m * outer
    wheels = np.arange(len(WHEEL_NAMES))
    selection = np.zeros((len(WHEEL_NAMES), len(names)))
    selection[wheels, HUB_DOFS] = 1.0
    if len(names) > DOF_COUNT:   # the rail masses: the first layer's 8 DOFs
        selection[wheels, DOF_COUNT + wheels] = -1.0
    return SystemMatrices(mass=mass_matrix(params), suspension_stiffness=stiffness,
                          damping=damping, contact_selection=selection,
                          contact=HertzContact.from_parameters(params), dof_names=names)


@dataclass(frozen=True)
class StaticEquilibrium:
    """Static state under gravity on a level rail, measured from the unloaded configuration.

    Attributes:
        displacement_m: the DOF displacements (m or rad, negative bounce = sag).
        element_compression_m: element name -> compression (m), contacts included.
        contact_load_n: the 8 wheel-rail loads (N).
        dof_names: the DOFs of ``displacement_m``.
    """

    displacement_m: np.ndarray
    element_compression_m: dict[str, float]
    contact_load_n: np.ndarray
    dof_names: tuple[str, ...] = DOF_NAMES

    def sag_m(self, dof_name: str) -> float:
        """Downward static displacement of a bounce DOF (m, positive = down)."""
        return -float(self.displacement_m[self.dof_names.index(dof_name)])


def static_equilibrium(params: VehicleParameters) -> StaticEquilibrium:
    """Solve the static equilibrium under gravity with Hertz contact on a level rail.

    Every wheel carries the same load P0 (the vehicle is symmetric), so replacing each contact
    by its secant spring P0/δ0 gives the exact nonlinear solution in one linear solve.
    """
    matrices = assemble(params)
    contact = matrices.contact
    selection = matrices.contact_selection
    stiffness = (matrices.suspension_stiffness
                 + contact.secant_stiffness_n_per_m * selection.T @ selection)
    bounce = np.array([name.endswith('_bounce') for name in matrices.dof_names])
    gravity_load = np.where(bounce, -params.gravity_m_per_s2 * np.diag(matrices.mass), 0.0)
    displacement = scipy.linalg.solve(stiffness, gravity_load, assume_a='pos')
    compression = {element.name: -float(element.gradient @ displacement)
                   for element in elements(params)}
    contact_compression = -selection @ displacement
    for wheel, value in zip(WHEEL_NAMES, contact_compression):
        compression[f'contact_{wheel}'] = float(value)
    return StaticEquilibrium(displacement_m=displacement, element_compression_m=compression,
                             contact_load_n=contact.secant_stiffness_n_per_m * contact_compression,
                             dof_names=matrices.dof_names)


def modal_frequencies_hz(matrices: SystemMatrices) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies (Hz, ascending) and mass-normalised mode shapes.

    Solves K φ = ω² M φ with ``scipy.linalg.eigh`` on the linear-contact stiffness.
    """
    eigenvalues, shapes = scipy.linalg.eigh(matrices.stiffness, matrices.mass)
    return np.sqrt(np.maximum(eigenvalues, 0.0)) / (2.0 * np.pi), shapes


def dominant_dof(shape: np.ndarray, mass: np.ndarray,
                 names: tuple[str, ...] = DOF_NAMES) -> str:
    """Name of the DOF (of ``names``) that holds most of a mode's kinetic energy."""
    return names[int(np.argmax(np.diag(mass) * shape ** 2))]
