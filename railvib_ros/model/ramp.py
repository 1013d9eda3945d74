"""A live change of the elastic layer (Ks3, Cs3): at once, or ramped in stages.

A ramp goes from the values in effect to the target in stages ``elastic_layer_ramp_stage_s``
apart, Ks3 geometric and Cs3 linear between the two values, the last stage exactly the target.
With linear contact every step within a stage blends the outputs of the two stages' models
(an effective Ks3 moving every step, so that no stage switch kicks the hub modes); with Hertz
contact each stage is installed whole. :class:`RampProgress` is where a simulator is in it.
"""
from __future__ import annotations

import collections
from dataclasses import dataclass

import numpy as np

from railvib_ros.errors import ParameterRangeError
from railvib_ros.model.compiled import CompiledModel
from railvib_ros.model.parameters import SimulationSettings, VehicleParameters

__all__ = ['blended_elastic_layer', 'check_elastic_layer_change', 'ElasticLayerPlan',
           'ramp_stage_parameters', 'RampProgress']


@dataclass(frozen=True)
class ElasticLayerPlan:
    """A compiled change of the elastic layer: one model per stage, ``stage_steps`` apart
    (one model and 0 for a change at once)."""

    models: tuple[CompiledModel, ...]
    stage_steps: int


def check_elastic_layer_change(stiffness_n_per_m: float | None, damping_n_s_per_m: float | None,
                               ramp_s: float) -> None:
    """Refuse a change the model cannot take (``None``: that value is kept).

    Raises:
        ParameterRangeError: for a non-finite or non-positive stiffness, a non-finite or
            negative damping or ramp.
    """
    if stiffness_n_per_m is not None and not (np.isfinite(stiffness_n_per_m)
                                              and stiffness_n_per_m > 0):
        raise ParameterRangeError(
            f'elastic-layer stiffness must be finite and > 0 N/m, got {stiffness_n_per_m}')
    if damping_n_s_per_m is not None and not (np.isfinite(damping_n_s_per_m)
                                              and damping_n_s_per_m >= 0):
        raise ParameterRangeError(
            f'elastic-layer damping must be finite and >= 0 N·s/m, got {damping_n_s_per_m}')
    if not (np.isfinite(ramp_s) and ramp_s >= 0):
        raise ParameterRangeError(f'stiffness ramp must be finite and >= 0 s, got {ramp_s}')


def ramp_stage_parameters(start: VehicleParameters, target: VehicleParameters, *,
                          ramp_s: float, settings: SimulationSettings,
                          ) -> tuple[int, tuple[VehicleParameters, ...]]:
    """The steps a stage lasts and the parameters at each stage's end, from ``start`` to
    ``target`` over ``ramp_s`` (rounded to whole stages); ``(0, (target,))`` when that rounds
    to none: the change at once."""
    stage_steps = max(1, int(round(settings.elastic_layer_ramp_stage_s
                                   / settings.output_step_s)))
    stages = int(round(ramp_s / (stage_steps * settings.output_step_s)))
    if stages == 0:
        return 0, (target,)
    fractions = np.arange(1, stages + 1) / stages
    k0, k1 = start.elastic_layer_stiffness_n_per_m, target.elastic_layer_stiffness_n_per_m
    c0, c1 = start.elastic_layer_damping_n_s_per_m, target.elastic_layer_damping_n_s_per_m
    # the last stage exactly the target, not its value rounded through the powers
    return stage_steps, tuple(start.with_elastic_layer(
        stiffness_n_per_m=k1 if fraction == 1.0 else k0 * (k1 / k0) ** fraction,
        damping_n_s_per_m=c1 if fraction == 1.0 else c0 + (c1 - c0) * fraction)
        for fraction in fractions)


def blended_elastic_layer(start: VehicleParameters, end: VehicleParameters,
                          weight: float) -> VehicleParameters:
    """The parameters ``weight`` of the way from ``start`` to ``end`` (Ks3 geometric, Cs3
    linear): the effective values of a blended step."""
    return start.with_elastic_layer(
        stiffness_n_per_m=start.elastic_layer_stiffness_n_per_m ** (1 - weight)
        * end.elastic_layer_stiffness_n_per_m ** weight,
        damping_n_s_per_m=(1 - weight) * start.elastic_layer_damping_n_s_per_m
        + weight * end.elastic_layer_damping_n_s_per_m)


class RampProgress:
    """The stages of a ramp still ahead and the steps taken into the first of them.

    Attributes:
        blended_params: the effective parameters of the last blended step, if the stage in
            progress blends (linear contact), else ``None``.
    """

    def __init__(self) -> None:
        self._stages: collections.deque[CompiledModel] = collections.deque()
        self._stage_steps = 0
        self._progress = 0
        self.blended_params: VehicleParameters | None = None

    @property
    def active(self) -> bool:
        """Whether stages are still ahead."""
        return bool(self._stages)

    @property
    def next_stage(self) -> CompiledModel:
        """The model at the end of the stage in progress."""
        return self._stages[0]

    @property
    def past_half(self) -> bool:
        """Whether the stage in progress is half-way through or more (active ramps only)."""
        return self._progress * 2 >= self._stage_steps

    @property
    def progress(self) -> int:
        """Steps taken into the stage in progress."""
        return self._progress

    @property
    def weight(self) -> float:
        """How far through the stage in progress the last step is (0-1)."""
        return self._progress / self._stage_steps

    def begin(self, plan: ElasticLayerPlan) -> None:
        """Start ``plan``'s stages from the next step on, replacing any ahead."""
        self._stages = collections.deque(plan.models)
        self._stage_steps = plan.stage_steps
        self._progress = 0

    def clear(self) -> None:
        """Drop the stages ahead (a change at once replaces the ramp)."""
        self._stages.clear()
        self.blended_params = None

    def advance(self) -> CompiledModel:
        """Count one more step into the stage in progress; the model at its end."""
        self._progress += 1
        return self._stages[0]

    def finish_stage(self) -> CompiledModel | None:
        """After a step: the model at the stage's end if the stage is complete (it is left
        behind), else ``None``."""
        if self._progress != self._stage_steps:
            return None
        self._progress = 0
        self.blended_params = None
        return self._stages.popleft()
