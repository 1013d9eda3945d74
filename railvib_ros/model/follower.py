"""The vehicle on a stream of front-axle samples, segment by segment (no ROS).

:class:`TrackFollower` maps the samples to the wheels (:class:`WheelInputBuffer`) and steps the
simulator on them. A stream is a sequence of *segments* (:mod:`railvib_ros.protocol.stream` says
when a new one begins: a restarted generator, a stream that moved): on each the vehicle starts at
rest in static equilibrium on the segment's first rail heights, level behind them, so a
restart never reaches the model as a rail step. A vehicle at rest on a rail in motion (heights
and slopes that are not 0) would still start with an impact, so such a segment's rail is faded
in from its first heights, raised-cosine over ``segment_fade_in_s`` (vehicle.yaml), as the
generator fades its profile in from 0 at its start; those steps are flagged ``bridged``. Ending
a segment (a new one begins, or :meth:`TrackFollower.finish_segment` at the stream's end) first
takes its last steps on the rail continued past its last sample (flagged ``bridged``); the step
index goes on, and samples after an end begin a new segment.

A step is flagged ``under_sampled`` where its input cannot carry the response it computes:
within the reconstruction's reach of a wheel's rail sample whose 4th difference |Δ⁴r| exceeds
``under_sampled_fourth_difference_m`` × n^``under_sampled_rate_exponent`` (n samples a step),
and ``under_sampled_hold_s`` after it (vehicle.yaml). |Δ⁴r| is the rail's content near the
input's Nyquist rate (h⁴·r'''' on a rail smooth on the sample spacing h, ~2h·Δs at a kink of
slope change Δs): an impact (a dip, a joint, a flat) sampled too coarsely for its contact
response. The same error needs a larger |Δ⁴r| at a higher rate, where the reconstruction's
ringing lies further above the wheel's resonances.
"""
from __future__ import annotations

import collections
import itertools
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from railvib_ros.model.assembly import WHEEL_NAMES
from railvib_ros.model.outputs import StepResult
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_flats import WheelFlat, wheel_flat_heights
from railvib_ros.model.wheel_inputs import WheelInputBuffer

__all__ = ['FollowedStep', 'TrackFollower']


@dataclass(frozen=True)
class FollowedStep:
    """One step's outputs and what the step record says about it."""

    result: StepResult
    step_index: int
    segment: int
    bridged: bool     # the rail of this step was partly synthesised
    starved: bool     # the first step after the stepping loop waited for input
    under_sampled: bool   # within reach of rail content the input rate cannot carry


class TrackFollower:
    """Steps ``simulator`` on front-axle samples (position, left, right, bridged flag).

    Args:
        simulator: a new simulator (no push yet).
        trailing_m: distances of the axles behind the front axle (m).
        wheel_flats: flats of the wheels (:mod:`railvib_ros.model.wheel_flats`), added to each
            wheel's rail at the distance rolled since the segment's first sample.
    """

    def __init__(self, simulator: VehicleSimulator, trailing_m: np.ndarray, *,
                 wheel_flats: Sequence[WheelFlat] = ()) -> None:
        self._simulator = simulator
        self._wheel_flats = tuple(wheel_flats)
        self._rolled_from_m = 0.0
        self._trailing_m = np.asarray(trailing_m, dtype=float)
        self._kernel = kernel(simulator.settings.rail_reconstruction)
        self._buffer: WheelInputBuffer | None = None
        self._segment = -1
        self._starting = False
        settings = simulator.settings
        self._fade_steps = int(round(settings.segment_fade_in_s / settings.output_step_s))
        self._fade_step = self._fade_steps     # steps of the current fade done
        self._fade_from = np.zeros(2)          # left, right height the fade starts from (m)
        # (bridged, starved, rough) per step pushed and not yet taken
        self._flags: collections.deque = collections.deque()
        self._rough_limit_m = (settings.under_sampled_fourth_difference_m
                               * simulator.input_samples_per_step
                               ** settings.under_sampled_rate_exponent)
        per_step = simulator.input_samples_per_step
        # a rough sample reaches back over the reconstruction's history (the hold covers it)
        # and ahead over its look-ahead: the steps still pending when it is pushed, however
        # the steps come (one by one, or a tick's at once)
        self._hold_steps = max(int(round(settings.under_sampled_hold_s
                                         / settings.output_step_s)),
                               -(-self._kernel.history // per_step))
        self._reach_ahead = simulator.lookahead_steps
        self._last_samples = np.zeros((0, len(WHEEL_NAMES)))  # the segment's last 4 (m)
        self._since_rough = self._hold_steps + 1   # steps taken since the last rough one

    @property
    def simulator(self) -> VehicleSimulator:
        """The simulator being stepped."""
        return self._simulator

    @property
    def segment(self) -> int:
        """The current segment (−1 before the first sample)."""
        return self._segment

    def push(self, samples: Sequence[Sequence[float]], *, new_segment: bool = False,
             starved: bool = False) -> list[FollowedStep]:
        """Add one output step's samples; return the steps this completes.

        Args:
            samples: ``input_samples_per_step`` rows (position m, left m, right m, bridged,
                anything after that is not read).
            new_segment: these samples begin a new segment (the first ones always do).
            starved: the stepping loop waited for these samples.
        """
        return self.push_steps([samples], new_segment=new_segment, starved=starved)

    def push_steps(self, steps_samples: Sequence[Sequence[Sequence[float]]], *,
                   new_segment: bool = False, starved: bool = False) -> list[FollowedStep]:
        """Add several output steps' samples at once (a lock-step chunk): the same steps as
        :meth:`push` on each in turn, with the samples mapped to the wheels in one go.
        ``new_segment`` and ``starved`` are about the first step."""
        per_step = len(steps_samples[0])
        rows = np.array([row[:4] for samples in steps_samples for row in samples], dtype=float)
        steps: list[FollowedStep] = []
        if new_segment or self._buffer is None:
            if self._buffer is not None:
                steps += self.finish_segment()
            self._segment += 1
            self._buffer = WheelInputBuffer(trailing_m=self._trailing_m, kernel=self._kernel)
            self._starting = True
            self._fade_from = rows[0, 1:3].copy()
            self._rolled_from_m = float(rows[0, 0])
            # a stream starting at rest (the generator's fade-in from height 0) needs none
            self._fade_step = 0 if np.any(self._fade_from) else self._fade_steps
        if self._fade_step < self._fade_steps:
            self._fade(rows, per_step)
        self._buffer.push_many(rows[:, 0], rows[:, 1], rows[:, 2])
        heights = self._buffer.heights_at_many(rows[:, 0])
        if self._wheel_flats:
            heights += wheel_flat_heights(self._wheel_flats, WHEEL_NAMES,
                                          rows[:, 0] - self._rolled_from_m)
        heights = heights.reshape(len(steps_samples), per_step, -1)
        if self._starting:
            self._starting = False
            self._simulator.restart_on_rail(heights[0, 0])
        bridged: np.ndarray = np.any(rows[:, 3].reshape(-1, per_step) != 0.0, axis=1)
        rough = self._rough_steps(heights)
        self._flags.extend((bool(flag), starved and index == 0, bool(rough[index]))
                           for index, flag in enumerate(bridged))
        simulator = self._simulator
        if len(heights) == 1:
            result = simulator.push(heights[0])
            results = [] if result is None else [result]
        else:  # several steps as a whole: the same outputs, 4-6x faster (model/filterbank.py)
            results = simulator.run(heights if per_step > 1 else heights[:, 0],
                                    flush=False).steps(simulator.step_index)
        steps += [self._followed(result) for result in results]
        return steps

    def _rough_steps(self, heights: np.ndarray) -> np.ndarray:
        """Per step of ``heights`` (steps, per_step, wheels; m): whether a sample's 4th
        difference (with the 4 before it in the segment) exceeds the limit on any wheel."""
        samples = np.concatenate((self._last_samples, heights.reshape(-1, heights.shape[-1])))
        self._last_samples = samples[-4:]
        # each difference ends at the newest sample of its five (written out: np.diff's four
        # passes cost the 1 kHz wake per step ~7 µs more)
        fourth = np.abs(samples[4:] + samples[:-4] + 6.0 * samples[2:-2]
                        - 4.0 * (samples[3:-1] + samples[1:-3]))
        missing = heights.shape[0] * heights.shape[1] - len(fourth)  # a segment's first 4
        if missing:
            fourth = np.vstack((np.zeros((missing, fourth.shape[1])), fourth))
        return fourth.reshape(len(heights), -1).max(axis=1) > self._rough_limit_m

    def _fade(self, rows: np.ndarray, per_step: int) -> None:
        """Raise the rail from the segment's first heights, sample by sample (in place)."""
        numbers = self._fade_step + 1 + np.arange(len(rows) // per_step)
        numbers = numbers[numbers <= self._fade_steps]
        self._fade_step = int(numbers[-1])
        fading = rows[:len(numbers) * per_step]
        # each sample at its own time: a weight held over a step's samples steps the rail
        progress = (numbers[:, None] - 1 + np.arange(1, per_step + 1) / per_step).ravel()
        weight = 0.5 - 0.5 * np.cos(np.pi * progress / self._fade_steps)
        fading[:, 1:3] = self._fade_from + weight[:, None] * (fading[:, 1:3] - self._fade_from)
        fading[:, 3] = 1.0

    def finish_segment(self) -> list[FollowedStep]:
        """Take the current segment's remaining steps on its rail continued past the end; the
        next samples begin a new segment."""
        steps = [self._followed(result, bridged=True) for result in self._simulator.flush()]
        self._flags.clear()
        self._buffer = None
        self._last_samples = self._last_samples[:0]
        self._since_rough = self._hold_steps + 1
        return steps

    def _followed(self, result: StepResult, *, bridged: bool = False) -> FollowedStep:
        """The step of ``result``, with the flags of the oldest step pushed and not taken."""
        was_bridged, starved, rough = self._flags.popleft()
        self._since_rough = 0 if rough else self._since_rough + 1
        ahead = any(flags[2] for flags in itertools.islice(self._flags, self._reach_ahead))
        return FollowedStep(result=result, step_index=result.step_index,
                            segment=self._segment, bridged=bridged or was_bridged,
                            starved=starved,
                            under_sampled=ahead or self._since_rough <= self._hold_steps)
