"""Vehicle parameters and integration settings of the 25-DOF model (SI units)."""
from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass

from railvib_ros.config import Field, in_range, non_negative, one_of, positive
from railvib_ros.model.reconstruction import Reconstruction

__all__ = ['ContactModel', 'ElasticLayerRange', 'Integrator', 'SIMULATION_SCHEMA',
           'SimulationSettings', 'TRACK_LAYER_SCHEMA', 'TrackLayer', 'TrackSupport',
           'VEHICLE_SCHEMA', 'VehicleParameters']


class ContactModel(str, enum.Enum):
    """Wheel-rail normal contact law."""

    LINEAR = 'linear'  # Hertz linearised at the static load P0 (the paper's choice)
    HERTZ = 'hertz'    # P = C_H·δ^{3/2} for δ > 0, 0 otherwise (loss of contact)


class Integrator(str, enum.Enum):
    """Time integration scheme."""

    NEWMARK = 'newmark'  # average acceleration, α = 0.25, δ = 0.5 (the paper's)
    EXACT = 'exact'      # matrix exponential of the reconstructed rail (linear contact only)


@dataclass(frozen=True)
class TrackLayer:
    """One lumped mass of the track under a wheel, on the spring-damper below it."""

    name: str
    mass_kg: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float


@dataclass(frozen=True)
class TrackSupport:
    """The track under each wheel: lumped masses from the rail down, each on a spring-damper
    to the next and the last to the ground, moving with the wheel (no rail bending, no
    sleeper passing). The wheel-rail contact acts between the hub and the first mass."""

    name: str
    layers: tuple[TrackLayer, ...]


@dataclass(frozen=True)
class ElasticLayerRange:
    """The elastic-layer Ks3 (N/m) and Cs3 (N·s/m) a preset may be set to, bounds included:
    in its file and by a live change (``config/vehicle.yaml`` says where each comes from)."""

    stiffness_n_per_m: tuple[float, float]
    damping_n_s_per_m: tuple[float, float]

    def problem(self, stiffness_n_per_m: float | None = None,
                damping_n_s_per_m: float | None = None) -> str | None:
        """Why a layer of these values (``None``: not changed) is outside, or ``None``."""
        for name, value, (low, high), unit in (
                ('stiffness Ks3', stiffness_n_per_m, self.stiffness_n_per_m, 'N/m'),
                ('damping Cs3', damping_n_s_per_m, self.damping_n_s_per_m, 'N·s/m')):
            if value is not None and not low <= value <= high:
                return (f'elastic-layer {name} {value:g} {unit} is outside the preset\'s '
                        f'range {low:g}-{high:g} {unit} (config/vehicle.yaml)')
        return None


@dataclass(frozen=True)
class VehicleParameters:
    """Masses, suspension, elastic layer, geometry and contact material of one vehicle.

    Stiffness and damping values are per element (one spring / damper): 4 secondary, 8 primary,
    8 elastic layers. Lateral arms are distances from the track centre line. ``track_support``
    is the track under each wheel; ``None`` is the paper's rigid track (the rail only an input).
    """

    gravity_m_per_s2: float
    car_mass_kg: float
    car_pitch_inertia_kg_m2: float
    car_roll_inertia_kg_m2: float
    bogie_mass_kg: float
    bogie_pitch_inertia_kg_m2: float
    bogie_roll_inertia_kg_m2: float
    wheelset_mass_kg: float
    wheelset_roll_inertia_kg_m2: float
    hub_mass_kg: float
    primary_stiffness_n_per_m: float
    primary_damping_n_s_per_m: float
    secondary_stiffness_n_per_m: float
    secondary_damping_n_s_per_m: float
    elastic_layer_stiffness_n_per_m: float
    elastic_layer_damping_n_s_per_m: float
    axle_half_spacing_m: float
    bogie_half_spacing_m: float
    primary_lateral_arm_m: float
    secondary_lateral_arm_m: float
    wheel_lateral_arm_m: float
    wheel_radius_m: float
    rail_head_radius_m: float
    youngs_modulus_pa: float
    poisson_ratio: float
    hertz_coefficient: str
    """How C_H of P = C_H·δ^{3/2} is found (:class:`~railvib_ros.model.contact.HertzContact`):
    ``paper`` (eq. 17a, from E, μ and the two radii) or ``zhai`` (Zhai's empirical G of a
    conical tread, from the wheel radius)."""
    sweep_ks3_scale: float
    track_support: TrackSupport | None = None
    elastic_layer_range: ElasticLayerRange | None = None
    """What Ks3 and Cs3 may be set to (``None``: anything the model can take)."""

    def with_elastic_layer(
        self, *, stiffness_n_per_m: float | None = None, damping_n_s_per_m: float | None = None,
    ) -> VehicleParameters:
        """Return a copy with a new elastic-layer stiffness and/or damping."""
        return dataclasses.replace(
            self, elastic_layer_stiffness_n_per_m=float(
                self.elastic_layer_stiffness_n_per_m if stiffness_n_per_m is None
                else stiffness_n_per_m),
            elastic_layer_damping_n_s_per_m=float(
                self.elastic_layer_damping_n_s_per_m if damping_n_s_per_m is None
                else damping_n_s_per_m))


@dataclass(frozen=True)
class SimulationSettings:
    """How the model is stepped: output step, sub-steps, contact law, integrator, rail."""

    output_step_s: float
    substeps: int
    contact_model: ContactModel
    integrator: Integrator
    rail_reconstruction: Reconstruction
    hertz_tolerance_n: float
    elastic_layer_ramp_stage_s: float
    elastic_layer_ramp_s_per_decade: float
    """A live change of Ks3 is ramped over at least this (s) per decade it spans."""
    segment_fade_in_s: float
    absurd_static_deflection_m: float
    under_sampled_fourth_difference_m: float
    """A step is flagged ``under_sampled`` near a wheel's rail sample whose 4th difference
    exceeds this (m) at one sample a step, × samples a step ** the exponent below: content
    near the input's Nyquist rate the reconstruction cannot carry."""
    under_sampled_rate_exponent: float
    under_sampled_hold_s: float
    """... and for this long after it (s): the response to the mis-resolved impact."""

    @property
    def model_step_s(self) -> float:
        """Integration step in s (output step divided by the sub-steps)."""
        return self.output_step_s / self.substeps


# What a file may give each value: envelopes wide around the rail vehicles there are, trams to
# locomotives (Iwnicki (ed.), Handbook of Railway Vehicle Dynamics, CRC 2006, ch. 2-3; the
# paper's Table 1 in both readings inside), so that a value outside is a slip, not a vehicle
# (a hub of 1e-12 kg). Stiffnesses admit Table 1 as printed (1.7e3 N/m): the static sag it
# gives is what judges that (static_deflection_warning); the elastic layer is judged against
# the preset's own elastic_layer_range.
_ENVELOPES = {
    'gravity_m_per_s2': (9.7, 9.9),               # Earth's surface: 9.78-9.83
    'car_mass_kg': (5.0e3, 2.0e5),
    'car_pitch_inertia_kg_m2': (1.0e4, 3.0e7),    # ~m·L²/12: 1.7e6 for 52 t over 20 m
    'car_roll_inertia_kg_m2': (1.0e3, 5.0e6),
    'bogie_mass_kg': (300.0, 2.0e4),
    'bogie_pitch_inertia_kg_m2': (50.0, 5.0e4),
    'bogie_roll_inertia_kg_m2': (50.0, 5.0e4),
    'wheelset_mass_kg': (200.0, 5.0e3),
    'wheelset_roll_inertia_kg_m2': (20.0, 5.0e3),
    'hub_mass_kg': (10.0, 2.0e3),                 # the tyre and hub outside the rubber
    'primary_stiffness_n_per_m': (1.0e3, 1.0e8),
    'primary_damping_n_s_per_m': (0.0, 1.0e6),
    'secondary_stiffness_n_per_m': (1.0e3, 1.0e8),
    'secondary_damping_n_s_per_m': (0.0, 1.0e6),
    'axle_half_spacing_m': (0.5, 2.5),            # bogie wheelbases 1-5 m
    'bogie_half_spacing_m': (1.0, 15.0),
    'primary_lateral_arm_m': (0.3, 2.5),
    'secondary_lateral_arm_m': (0.3, 2.5),
    'wheel_lateral_arm_m': (0.3, 2.0),            # half the contact spacing: 0.5-0.87 m
    'wheel_radius_m': (0.15, 0.65),
    'rail_head_radius_m': (0.08, 1.0),            # rail crowns: 0.2-0.5 m
    'youngs_modulus_pa': (1.5e11, 2.5e11),        # wheel and rail steels
    'poisson_ratio': (0.25, 0.35),
}

VEHICLE_SCHEMA: dict[str, Field] = {
    'elastic_layer_stiffness_n_per_m': Field(float, positive),
    'elastic_layer_damping_n_s_per_m': Field(float, non_negative),
    'hertz_coefficient': Field(str, one_of('paper', 'zhai')),
    'sweep_ks3_scale': Field(float, positive),
    **{key: Field(float, in_range(*bounds)) for key, bounds in _ENVELOPES.items()},
}

TRACK_LAYER_SCHEMA: dict[str, Field] = {
    'name': Field(str),
    'mass_kg': Field(float, positive),
    'stiffness_n_per_m': Field(float, positive),
    'damping_n_s_per_m': Field(float, non_negative),
}

SIMULATION_SCHEMA: dict[str, Field] = {
    'output_step_s': Field(float, in_range(1e-5, 0.01)),
    'substeps': Field(int, in_range(1, 1000)),
    'contact_model': Field(str, one_of(*(m.value for m in ContactModel))),
    'integrator': Field(str, one_of(*(i.value for i in Integrator))),
    'rail_reconstruction': Field(str, one_of(*(r.value for r in Reconstruction))),
    'hertz_tolerance_n': Field(float, positive),
    'elastic_layer_ramp_stage_s': Field(float, in_range(1e-4, 1.0)),
    'elastic_layer_ramp_s_per_decade': Field(float, in_range(0.0, 60.0)),
    'segment_fade_in_s': Field(float, in_range(0.0, 10.0)),
    'absurd_static_deflection_m': Field(float, positive),
    'under_sampled_fourth_difference_m': Field(float, positive),
    'under_sampled_rate_exponent': Field(float, in_range(0.0, 4.0)),
    'under_sampled_hold_s': Field(float, in_range(0.0, 10.0)),
}
