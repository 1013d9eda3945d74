"""Whole runs of the linear-contact step as a bank of first-order recursions (compiled code).

Between changes of Ks3 an output step of the linear-contact model is linear and time-invariant,

    X[n+1] = T·X[n] + W·u[n],        Y[n+1] = O_X·X[n] + O_u·u[n],

X = [q, q̇, q̈] (3n values, 75 on a rigid track), u[n] = [r[n·s], …, r[n·s + w − 1]] the
step's window of w rail samples (8 wheels each; s samples per step) and Y the step's outputs
(hub accelerations, contact forces, floor accelerations), whose X columns are combinations of
T's rows. Stepped in Python this costs ~9 µs per step; here a run becomes a few matrix
products over all its steps and one compiled forward substitution, in four moves.

1. q̈ is an output, not a state. T's q̈ columns are combinations of its (q, q̇) columns,
   T_q̈ = T_x·Z (the exact propagator never reads q̈: Z = 0; Newmark's map annihilates
   (h²/4·a, −h/2·a, a), h the sub-step). With R = [I | Z] and y = R·X (50 values),
   T·X = T_x·y. Z comes from least squares on the rows each weighted by 1/its norm, so that the
   displacement rows count as much as the ~ω² acceleration rows.
2. Relative to the rail. A long-wavelength rail lifts the whole vehicle by centimetres while
   the hubs accelerate by a few m/s², differences of terms of k_H/m_hub times the lift
   (~1e5 m/s²) that magnify every rounding of the operands. The recursion therefore runs on
   ξ[n] = X[n] − S·r[n·s], the deviation from the static equilibrium S·r on the window's
   first sample (S the fixed point of the step on a level rail, (I − T)·S = W·(1 ⊗ I)), and
   takes the rail as that sample and the differences d[i] = r[i+1] − r[i]: any map of the
   window, Σ_o b_o·r[o], is σ·r[0] + Σ_i β_i·d[i] with σ = Σ_o b_o and β_i = Σ_{o>i} b_o, and
   a level rail neither forces ξ nor moves the accelerations, so σ ≈ 0 there. Same map,
   small operands: on the default track the hub accelerations come out ~2e-11 m/s² from an
   extended-precision run, the step loop's ~4e-10 (test/model/test_filterbank.py).
3. Modal form. R·T_x = D·V·Λ·V⁻¹·D⁻¹ with D the diagonal balancing of
   ``scipy.linalg.matrix_balance`` (the balanced eigenvector matrix has a condition number of
   ~1e2 for these vehicles, ~1e4 unbalanced): z = V⁻¹·D⁻¹·R·ξ decouples into
   z_k[n+1] = λ_k·z_k[n] + f_k[n]. The state is real, so of a conjugate pair only one is run
   and contributes 2·Re(…).
4. The window out of the recursions. f_k[n] = σ_k·r[n·s] + Σ_t β_k,t·D[n+t] over the blocks
   D[n] = (d[n·s], …, d[n·s + s − 1]) of one step, t < K = ⌈(w − 1)/s⌉. Then
   z_k[n] = v_k[n] + Σ_{t<K−1} a_k,t·D[n+t] with a_k,t = Σ_{t'>t} β_k,t'·λ_k^(t'−t−1) and

       v_k[n+1] = λ_k·v_k[n] + σ_k·r[n·s] + c_k·D[n],      c_k = Σ_t β_k,t·λ_k^t

   (substitute and compare the coefficients of each D): recursions driven by one step's
   samples instead of the whole window, all of them one bidiagonal system solved by BLAS
   ``ztbsv`` (:func:`_chain_band`). The window enters once, in one product for all the
   outputs: with v[n] = Λ⁻¹·(v[n+1] − f[n]),
   Y[n+1] = Re(C·Λ⁻¹·v[n+1]) + σ_Y·r[n·s] + Σ_i E_i·d[n·s + i], C = O_x·D·V the outputs'
   modal rows and E folding in the a_k,t and the f[n] term.

A stack of banks (one per Ks3 in a sweep, or the simulator's one) runs over the same samples:
their forcing, recursions and window products are stacked into one call each. The last step's
state is computed as the step loop computes it, T·X[N−1] + W·u[N−1] (with T·X = T_x·y), so a
simulator goes on from it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg
import scipy.linalg.blas

__all__ = ['ModalFilterBank', 'modal_filter_bank', 'run_filter_banks']

# steps per block of a run: bounds the memory of a long run or a sweep and keeps a block's
# arrays in the core's cache (256 measured fastest among 64 … 1536, for one run and for 12)
_CHUNK_STEPS = 256


@dataclass(frozen=True)
class ModalFilterBank:
    """One linear time-invariant step in modal form (see the module docstring).

    The rail enters as the step's first sample r[n·s] and differences D[n] (the recursions)
    and as the window's w − 1 differences (the outputs); p modes are run, r outputs come out.

    Attributes:
        poles: (p,) λ_k, one of each conjugate pair.
        state_to_modal: (p, n) z = state_to_modal·ξ.
        static_state: S (n, channels), the static state per unit height of a level rail.
        lookahead: (p, (K − 1)·s·channels) z[n] − v[n] on d[n·s], … (the a_k,t).
        forcing: (p, (s + 1)·channels) [c_k | σ_k] on [D[n], r[n·s]].
        modal_to_output: (r, 2p) [Re | −Im] of C·Λ⁻¹: Y[n+1] = Re(C·Λ⁻¹·v[n+1]) + … on
            [Re v; Im v].
        window_output: (r, w·channels) Y[n+1] from d[n·s], …, d[n·s + w − 2], r[n·s].
        modal_to_state: (d, p) y = Re(modal_to_state·z).
        state_step: T_x (n, d), so that T·X = T_x·y.
        static_step: T·S (n, channels).
        input_step: W (n, w·channels).
        window: w, samples per window.
        samples_per_step: s.
    """

    poles: np.ndarray
    state_to_modal: np.ndarray
    static_state: np.ndarray
    lookahead: np.ndarray
    forcing: np.ndarray
    modal_to_output: np.ndarray
    window_output: np.ndarray
    modal_to_state: np.ndarray
    state_step: np.ndarray
    static_step: np.ndarray
    input_step: np.ndarray
    window: int
    samples_per_step: int

    @property
    def channels(self) -> int:
        """Values per rail sample."""
        return self.static_state.shape[1]


def _sample_and_differences(window_map: np.ndarray,
                            channels: int) -> tuple[np.ndarray, np.ndarray]:
    """σ (rows, channels) and β (rows, w − 1, channels) of a map Σ_o b_o·r[o] of a window:
    Σ_o b_o·r[o] = σ·r[0] + Σ_i β_i·(r[i+1] − r[i])."""
    blocks = window_map.reshape(window_map.shape[0], -1, channels)
    tails = np.cumsum(blocks[:, ::-1], axis=1)[:, ::-1]     # Σ_{o≥i} b_o
    return tails[:, 0], tails[:, 1:]


def modal_filter_bank(step_matrix: np.ndarray, output_rows: np.ndarray, *, dynamic_size: int,
                      channels: int, samples_per_step: int) -> ModalFilterBank:
    """Build the modal form of X⁺ = T·X + W·u with the outputs Y = O·[X, u].

    Args:
        step_matrix: [T | W] (n × (n + w·channels)); the state's first ``dynamic_size``
            values are the independent ones (q, q̇), the rest outputs of them (q̈).
        output_rows: O (r × (n + w·channels)), the per-step outputs on [X, u].
        dynamic_size: d, the independent states (50).
        channels: values per rail sample (8).
        samples_per_step: s, samples by which the window advances per step.
    """
    n, per_step = step_matrix.shape[0], samples_per_step
    transition, input_map = step_matrix[:, :n], step_matrix[:, n:]
    window = input_map.shape[1] // channels
    level = np.tile(np.eye(channels), (window, 1))          # the window of a level rail
    static = np.linalg.solve(np.eye(n) - transition, input_map @ level)
    first = np.zeros((channels, input_map.shape[1]))         # r[0] of the window
    first[:, :channels] = np.eye(channels)
    following = np.roll(first, per_step * channels, axis=1)  # r[0] of the next window
    # ξ⁺ = T·ξ + (T·S·r[0] + W·u − S·r[s]) and Y = O_X·ξ + (O_X·S·r[0] + O_u·u)
    state_sample, state_differences = _sample_and_differences(
        transition @ static @ first + input_map - static @ following, channels)
    output_state = output_rows[:, :n]
    output_sample, output_differences = _sample_and_differences(
        output_state @ static @ first + output_rows[:, n:], channels)

    dynamic, derived = transition[:, :dynamic_size], transition[:, dynamic_size:]
    combination = np.zeros((dynamic_size, n - dynamic_size))    # the exact propagator's Z
    if derived.any():
        row_weights = 1.0 / np.linalg.norm(transition, axis=1)[:, None]
        combination = np.linalg.lstsq(row_weights * dynamic, row_weights * derived,
                                      rcond=None)[0]
    reduce = np.hstack([np.eye(dynamic_size), combination])    # R: y = R·X
    balanced, (scale, _) = scipy.linalg.matrix_balance(reduce @ dynamic, permute=False,
                                                       separate=True)
    poles, vectors = np.linalg.eig(balanced)
    kept = poles.imag >= 0.0
    poles = poles[kept]
    to_modal = np.linalg.solve(vectors, np.diag(1.0 / scale))[kept] @ reduce
    to_state = scale[:, None] * vectors[:, kept] * np.where(poles.imag > 0.0, 2.0, 1.0)
    modal_output = output_state[:, :dynamic_size] @ to_state                # C

    # the modal forcing's differences in blocks of one step, β_k,t: (p, K, s·channels)
    blocks = math.ceil((window - 1) / per_step)
    beta = np.zeros((poles.size, blocks * per_step * channels), dtype=complex)
    beta[:, :(window - 1) * channels] = to_modal @ state_differences.reshape(n, -1)
    beta = beta.reshape(poles.size, blocks, -1)
    # a_t = Σ_{t'>t} β_t'·λ^(t'−t−1) backwards by a_{t−1} = β_t + λ·a_t, then c = β_0 + λ·a_0
    lookahead = np.empty((poles.size, blocks - 1, per_step * channels), dtype=complex)
    carried = np.zeros((poles.size, per_step * channels), dtype=complex)
    for block in range(blocks - 1, 0, -1):
        carried = beta[:, block] + poles[:, None] * carried
        lookahead[:, block - 1] = carried
    forcing = np.hstack([beta[:, 0] + poles[:, None] * carried, to_modal @ state_sample])
    lookahead = lookahead.reshape(poles.size, -1)           # on d[0], …, d[(K − 1)·s − 1]
    # Y[n+1] = Re(C·z[n]) + … with z[n] = v[n] + a·D[n…] and v[n] = Λ⁻¹·(v[n+1] − f[n])
    after = modal_output / poles
    folded = (modal_output @ lookahead).real.reshape(output_rows.shape[0], -1, channels)
    output_differences[:, :folded.shape[1]] += folded
    step_part = (after @ forcing).real
    output_differences[:, :per_step] -= step_part[:, :per_step * channels].reshape(
        output_rows.shape[0], per_step, channels)
    return ModalFilterBank(
        poles=poles, state_to_modal=to_modal, static_state=static, lookahead=lookahead,
        forcing=forcing, modal_to_output=np.hstack([after.real, -after.imag]),
        window_output=np.hstack([output_differences.reshape(output_rows.shape[0], -1),
                                 output_sample - step_part[:, per_step * channels:]]),
        modal_to_state=to_state, state_step=dynamic, static_step=transition @ static,
        input_step=input_map, window=window, samples_per_step=per_step)


def run_filter_banks(banks: Sequence[ModalFilterBank], states: np.ndarray,
                     samples: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Run ``steps`` steps of every bank from its state over the same rail samples.

    Args:
        banks: k banks of the same window, channels and samples per step.
        states: (k, n) the states X[0].
        samples: (L, channels) the rail samples; step i's window starts at sample
            i·samples_per_step (L ≥ (steps − 1)·samples_per_step + window).
        steps: N ≥ 1.

    Returns:
        The outputs Y[1…N] (k, N, r) and the states X[N] (k, n).
    """
    first = banks[0]
    channels, window, per_step = first.channels, first.window, first.samples_per_step
    differences = np.diff(samples, axis=0)
    # the recursions' inputs [D[n], r[n·s]] and the outputs' window of differences
    step_inputs = np.hstack([differences[:steps * per_step].reshape(steps, -1),
                             samples[:steps * per_step:per_step]])
    difference_windows = np.lib.stride_tricks.sliding_window_view(
        differences, (window - 1, channels))[::per_step, 0]
    ahead = first.lookahead.shape[1] // channels                  # (K − 1)·s differences
    poles = np.concatenate([bank.poles for bank in banks])
    forcing = np.vstack([bank.forcing for bank in banks])
    forcing_parts = np.vstack([forcing.real, forcing.imag])   # a real product, then complex
    window_output = np.vstack([bank.window_output for bank in banks])
    modes = np.cumsum([0] + [bank.poles.size for bank in banks])
    rows = first.window_output.shape[0]
    # v[0] = z[0] − a·D[0…]
    modal = np.concatenate([bank.state_to_modal @ (state - bank.static_state @ samples[0])
                            - bank.lookahead @ differences[:ahead].ravel()
                            for bank, state in zip(banks, states)])
    before_last = modal
    outputs = np.empty((len(banks), rows, steps))
    band = _chain_band(poles, min(steps, _CHUNK_STEPS))
    # a block's rows [d[n·s], …, d[n·s + w − 2], r[n·s]]: the operand of the window product
    operand = np.empty((min(steps, _CHUNK_STEPS), window * channels))
    for begin in range(0, steps, _CHUNK_STEPS):
        end = min(steps, begin + _CHUNK_STEPS)
        count = end - begin
        parts = forcing_parts @ step_inputs[begin:end].T
        chains = np.empty((poles.size, count), dtype=complex)
        chains.real, chains.imag = parts[:poles.size], parts[poles.size:]
        chains[:, 0] += poles * modal
        if band.shape[1] != chains.size:    # the last, shorter block
            band = _chain_band(poles, count)
        following = scipy.linalg.blas.ztbsv(1, band, chains.ravel(), lower=1, diag=1,
                                            overwrite_x=1).reshape(poles.size, count)
        before_last = following[:, -2] if count > 1 else modal
        modal = following[:, -1]
        real, imaginary = following.real.copy(), following.imag.copy()
        block = operand[:count]
        block[:, :-channels] = difference_windows[begin:end].reshape(count, -1)
        block[:, -channels:] = step_inputs[begin:end, -channels:]
        direct = window_output @ block.T
        for index, bank in enumerate(banks):
            own = slice(modes[index], modes[index + 1])
            outputs[index, :, begin:end] = (
                bank.modal_to_output[:, :bank.poles.size] @ real[own]
                + bank.modal_to_output[:, bank.poles.size:] @ imaginary[own]
                + direct[index * rows:(index + 1) * rows])
    last_start = (steps - 1) * per_step
    last = samples[last_start:last_start + window]
    finals = np.empty(states.shape)
    for index, bank in enumerate(banks):
        modal_last = before_last[modes[index]:modes[index + 1]] + bank.lookahead @ differences[
            last_start:last_start + ahead].ravel()
        dynamic = (bank.modal_to_state @ modal_last).real                 # y[N−1]
        finals[index] = (bank.state_step @ dynamic + bank.static_step @ last[0]
                         + bank.input_step @ last.ravel())
    return outputs.transpose(0, 2, 1), finals


def _chain_band(poles: np.ndarray, count: int) -> np.ndarray:
    """The band of v[i+1] = λ·v[i] + f[i], i < ``count``, for every pole, as one system.

    The chains, one after the other, are one unit lower bidiagonal system: −λ below the
    diagonal, 0 where a chain ends. Its forward substitution (BLAS ``ztbsv``, one call for all
    the modes of all the banks) is the recursion's own arithmetic, compiled. Returns the
    (2, poles · count) band storage, the diagonal row unread (unit diagonal).
    """
    band = np.ones((2, poles.size * count), dtype=complex, order='F')
    band[1] = np.repeat(-poles, count)
    band[1, count - 1::count] = 0.0
    return band
