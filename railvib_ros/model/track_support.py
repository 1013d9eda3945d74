"""The optional track under each wheel: lumped masses on spring-dampers, moving with the wheel.

A discretely supported rail spreads a wheel load over several rail seats. For a beam (bending
stiffness EI) on an elastic foundation of modulus k_f = k_seat/a (rail seats of static
stiffness k_seat every a metres), the point-load stiffness under the wheel is 2·k_f/β with
β = (k_f/(4EI))^{1/4} (Hetényi, "Beams on Elastic Foundation", University of Michigan Press,
1946, §2): the load acts as if on the 2/(β·a) seats of a length 2/β. A per-seat track (rail
mass over one bay, pad, sleeper, ballast, subgrade) lumped under a wheel therefore counts
2/(β·a) seats: masses, stiffnesses and dampings scaled by that count, so that the static
stiffness under the wheel is the beam's and each layer's frequencies are the seat's.

What a lumped support cannot represent: rail bending waves (the pinned-pinned resonance near
1 kHz, a receptance that varies along the bay), sleeper passing (the support is uniform),
interaction between neighbouring wheels through the rail, and ballast non-linearity.
"""
from __future__ import annotations

import dataclasses

from railvib_ros.model.parameters import TrackLayer, TrackSupport

__all__ = ['rail_seats_per_wheel', 'spread_over_rail_seats', 'static_stiffness_n_per_m']


def static_stiffness_n_per_m(layers: tuple[TrackLayer, ...]) -> float:
    """The springs of ``layers`` in series: the static stiffness under the top mass (N/m)."""
    return 1.0 / sum(1.0 / layer.stiffness_n_per_m for layer in layers)


def rail_seats_per_wheel(seat_layers: tuple[TrackLayer, ...], *, sleeper_spacing_m: float,
                         rail_bending_stiffness_n_m2: float) -> float:
    """2/(β·a): the rail seats a wheel load rests on (Hetényi 1946; the module docstring)."""
    foundation_n_per_m2 = static_stiffness_n_per_m(seat_layers) / sleeper_spacing_m
    beta_per_m = (foundation_n_per_m2 / (4.0 * rail_bending_stiffness_n_m2)) ** 0.25
    return 2.0 / (beta_per_m * sleeper_spacing_m)


def spread_over_rail_seats(name: str, seat_layers: tuple[TrackLayer, ...], *,
                           sleeper_spacing_m: float,
                           rail_bending_stiffness_n_m2: float) -> TrackSupport:
    """The support under one wheel of a track given per rail seat: every layer's mass,
    stiffness and damping times :func:`rail_seats_per_wheel`."""
    seats = rail_seats_per_wheel(seat_layers, sleeper_spacing_m=sleeper_spacing_m,
                                 rail_bending_stiffness_n_m2=rail_bending_stiffness_n_m2)
    return TrackSupport(name=name, layers=tuple(
        dataclasses.replace(layer, mass_kg=seats * layer.mass_kg,
                            stiffness_n_per_m=seats * layer.stiffness_n_per_m,
                            damping_n_s_per_m=seats * layer.damping_n_s_per_m)
        for layer in seat_layers))
