"""The vehicle's wheels by name (a light module: the protocol and the nodes name topics and
records by wheel without loading the model)."""
from __future__ import annotations

__all__ = ['AXLE_COUNT', 'SIDES', 'WHEEL_NAMES']

SIDES = ('left', 'right')
AXLE_COUNT = 4
WHEEL_NAMES: tuple[str, ...] = tuple(
    f'axle{axle}_{side}' for axle in range(1, AXLE_COUNT + 1) for side in SIDES)
"""``axle1_left, axle1_right, …, axle4_right``: the order of every per-wheel array."""
