"""Bounds of a plausible rail profile and the check of sampled rails against them.

A well-formed stream can still carry a rail no track has: a 1 m or 1e6 m height (one sample
or a whole chunk) would ring the model for seconds at 1e7 m/s² and more. The bounds in
``config/rail_bounds.yaml`` (height, slope, curvature of each rail, with their sources) cover
every spectrum and defect the package models with margin; the simulator refuses a chunk beyond
them (:mod:`railvib_ros.protocol.stream`, verdict ``implausible_rail``).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railvib_ros.config import config_path, Field, load_yaml, positive, validate

__all__ = ['RAIL_BOUNDS_FILE', 'RailBounds', 'load_rail_bounds']

RAIL_BOUNDS_FILE = 'rail_bounds.yaml'
_SCHEMA = {'max_height_m': Field(float, positive), 'max_slope': Field(float, positive),
           'max_curvature_per_m': Field(float, positive)}


@dataclass(frozen=True)
class RailBounds:
    """The largest height (m), slope and curvature (1/m) of a plausible rail."""

    max_height_m: float
    max_slope: float
    max_curvature_per_m: float

    def problem(self, positions_m: np.ndarray, heights_m: np.ndarray,
                before: np.ndarray | None = None) -> str:
        """Why the samples (positions (n,), heights (n, rails)) are not a plausible rail, or
        ``''``. ``before``: the samples just before them (rows of position and heights), so
        that a jump at the chunk's edge counts as well."""
        if before is not None and len(before):
            positions_m = np.concatenate([before[:, 0], positions_m])
            heights_m = np.vstack([before[:, 1:], heights_m])
        height = np.abs(heights_m).max()
        if height > self.max_height_m:
            return f'rail height {height:.4g} m beyond {self.max_height_m:g} m'
        if len(positions_m) < 2:
            return ''
        spacing_m = np.diff(positions_m)[:, None]
        slope = np.diff(heights_m, axis=0) / spacing_m
        steepest = np.abs(slope).max()
        if steepest > self.max_slope:
            return f'rail slope {steepest:.4g} beyond {self.max_slope:g}'
        if len(positions_m) < 3:
            return ''
        curvature = np.abs(np.diff(slope, axis=0) / (0.5 * (spacing_m[1:] + spacing_m[:-1])))
        if curvature.max() > self.max_curvature_per_m:
            return (f'rail curvature {curvature.max():.4g} 1/m beyond '
                    f'{self.max_curvature_per_m:g} 1/m')
        return ''


def load_rail_bounds(path: Path | str | None = None) -> RailBounds:
    """The bounds of ``config/rail_bounds.yaml`` (or of ``path``).

    Raises:
        ConfigError: one line naming the file and the key.
    """
    source = Path(path) if path is not None else config_path(RAIL_BOUNDS_FILE)
    return RailBounds(**validate(load_yaml(source), _SCHEMA, source=str(source)))
