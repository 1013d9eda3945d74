"""What the model puts out: the output names and the result types of a step and of a run.

Apart from the stepper on purpose: the step record, the comfort metrics and any reader of
results take the names and types from here without importing the simulator.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Generic, Sequence, TypeVar

import numpy as np

from railvib_ros.model.wheels import WHEEL_NAMES

__all__ = ['FLOOR_POINT_NAMES', 'ModelOutputs', 'OUTPUT_FIELDS', 'RunResult', 'StepResult']

FLOOR_POINT_NAMES = ('car_floor_front', 'car_floor_centre', 'car_floor_rear')

TimeT = TypeVar('TimeT', float, np.ndarray)


@dataclass(frozen=True)
class ModelOutputs(Generic[TimeT]):
    """The model's outputs, of one step (arrays over the 8 wheels, in WHEEL_NAMES order) or of
    many (one row per step): the one list of them that every result type shares.

    Attributes:
        time_s: model time at the end of the step (s).
        hub_acceleration_m_per_s2: vertical hub accelerations (up positive).
        contact_force_n: total wheel-rail contact forces (static P0 included; ≥ 0 with Hertz
            contact, the linear law's may be < 0 where contact_lost).
        contact_lost: True where the wheel is off the rail at the end of the step.
        floor_acceleration_m_per_s2: car floor vertical accelerations (FLOOR_POINT_NAMES).
    """

    time_s: TimeT
    hub_acceleration_m_per_s2: np.ndarray
    contact_force_n: np.ndarray
    contact_lost: np.ndarray
    floor_acceleration_m_per_s2: np.ndarray


OUTPUT_FIELDS = tuple(field.name for field in dataclasses.fields(ModelOutputs))

_WHEELS = (len(WHEEL_NAMES),)
# the shape of one step's value of each output
_OUTPUT_WIDTHS = {'time_s': (), 'hub_acceleration_m_per_s2': _WHEELS,
                  'contact_force_n': _WHEELS, 'contact_lost': _WHEELS,
                  'floor_acceleration_m_per_s2': (len(FLOOR_POINT_NAMES),)}


@dataclass(frozen=True)
class StepResult(ModelOutputs[float]):
    """Outputs of one output step; ``step_index``: steps taken up to and including it."""

    step_index: int = 0


@dataclass(frozen=True)
class RunResult(ModelOutputs[np.ndarray]):
    """Outputs of a run of steps (:meth:`VehicleSimulator.run`): one row per output step."""

    @classmethod
    def of_steps(cls, results: Sequence[StepResult]) -> RunResult:
        """The step results as rows (copies), in order; none gives an empty run."""
        return cls(**{name: np.array([getattr(r, name) for r in results],
                                     dtype=bool if name == 'contact_lost' else float
                                     ).reshape((-1,) + _OUTPUT_WIDTHS[name])
                      for name in OUTPUT_FIELDS})

    @classmethod
    def joined(cls, parts: Sequence[RunResult]) -> RunResult:
        """The runs one after the other (a single part is returned as it is, not copied)."""
        if len(parts) < 2:   # no copy of a whole run's arrays
            return parts[0] if parts else cls.of_steps([])
        return cls(**{name: np.concatenate([getattr(part, name) for part in parts])
                      for name in OUTPUT_FIELDS})

    def steps(self, last_step_index: int) -> list[StepResult]:
        """The rows as step results (views), the last one step ``last_step_index``."""
        first = last_step_index - len(self.time_s) + 1
        return [StepResult(time_s=float(time_s), step_index=first + row,
                           hub_acceleration_m_per_s2=self.hub_acceleration_m_per_s2[row],
                           contact_force_n=self.contact_force_n[row],
                           contact_lost=self.contact_lost[row],
                           floor_acceleration_m_per_s2=self.floor_acceleration_m_per_s2[row])
                for row, time_s in enumerate(self.time_s)]
