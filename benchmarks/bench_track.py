"""Track synthesis throughput: streaming 10 ms chunks of both rails vs real time, one core;
and a whole run's input for the four axles at once (offline), by the non-uniform FFT
(finufft) against the phasor table, interleaved in this process.

Run: ``.venv/bin/python benchmarks/bench_track.py``. OpenBLAS is limited to one thread before
numpy loads so the figure is for one core. A "sample" is one position with both rails.
"""
from __future__ import annotations

import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('OMP_NUM_THREADS', '1')

import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from railvib_ros.track.presets import load_track_config  # noqa: E402
from railvib_ros.track.synthesis import RailProfileSynthesizer  # noqa: E402

TARGET_RATIO_AT_10_KHZ = 20.0


def stream_rate(synth: RailProfileSynthesizer, rate_hz: float, seconds: float = 1.0) -> float:
    """Samples/s (both rails) streaming 10 ms chunks at ``rate_hz`` for ~``seconds``."""
    stream = synth.stream(sample_rate_hz=rate_hz)
    chunk = max(1, int(round(0.010 * rate_hz)))
    stream.next_chunk(chunk)                      # build the phasor table
    done, begin = 0, time.perf_counter()
    while time.perf_counter() - begin < seconds:
        for _ in range(20):
            stream.next_chunk(chunk)
        done += 20 * chunk
    return done / (time.perf_counter() - begin)


def direct_rate(synth: RailProfileSynthesizer, count: int = 20_000) -> float:
    """Samples/s of the direct evaluation at arbitrary positions."""
    x = np.sort(np.random.default_rng(0).uniform(0.0, 1000.0, count))
    begin = time.perf_counter()
    synth.evaluate(x)
    return count / (time.perf_counter() - begin)


def whole_run_ms(synth: RailProfileSynthesizer, count: int, step_m: float, *,
                 table: bool, repeats: int = 5) -> float:
    """Best of ``repeats`` (ms): ``count`` samples from the four axles' starts at once, by
    the phasor table (finufft hidden) or by the non-uniform FFT."""
    starts = np.array([0.0, -2.5, -18.0, -20.5]) + 25.0
    hidden = sys.modules.get('finufft')
    best = float('inf')
    try:
        if table:
            sys.modules['finufft'] = None  # type: ignore[assignment]
        for _ in range(repeats):
            begin = time.perf_counter()
            synth.evaluate_uniform_many(starts, count, step_m)
            best = min(best, time.perf_counter() - begin)
    finally:
        if hidden is None:
            sys.modules.pop('finufft', None)
        else:
            sys.modules['finufft'] = hidden
    return 1e3 * best


def main() -> int:
    """Print the table; return 0 if >= 20x real time at 10 kHz with the shipped presets."""
    config = load_track_config()
    ok = True
    print(f'{"preset":<20} {"M":>5} {"rate":>7} {"samples/s":>11} {"x RT 1kHz":>10} '
          f'{"x RT 10kHz":>10} {"direct/s":>9}')
    for name in ('fra_class_5_metro', 'paper_condition_1'):
        preset = config.preset(name)
        for count in (400, 800, 1600):
            with warnings.catch_warnings():
                warnings.simplefilter('ignore')
                synth = RailProfileSynthesizer.from_preset(preset, component_count=count)
            for rate in (1000.0, 10_000.0):
                if rate / 2 <= synth.band.frequencies_hz(preset.speed_m_per_s)[1]:
                    continue
                samples = stream_rate(synth, rate)
                direct = direct_rate(synth)
                print(f'{name:<20} {count:>5} {rate:>7.0f} {samples:>11.0f} '
                      f'{samples / 1000:>10.1f} {samples / 10000:>10.1f} {direct:>9.0f}')
                if count == preset.component_count and rate == preset.sample_rate_hz:
                    ok &= samples / 10000 >= TARGET_RATIO_AT_10_KHZ or rate < 10000
    print('target: >= 20x real time at 10 kHz (200000 samples/s, both rails):',
          'met' if ok else 'NOT met')
    preset = config.preset('paper_condition_1')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        synth = RailProfileSynthesizer.from_preset(preset)
    print(f'\nwhole run, 4 axles, M = {synth.frequencies_rad_per_m.size}: '
          f'{"samples":>8} {"table (ms)":>10} {"NUFFT (ms)":>10} {"ratio":>6}')
    for seconds, rate in ((12.0, 1000.0), (12.0, 10_000.0)):
        count = int(seconds * rate)
        step_m = preset.speed_m_per_s / rate
        times = [whole_run_ms(synth, count, step_m, table=table) for table in (True, False)]
        print(f'{f"{seconds:g} s at {rate / 1000:g} kHz":>36} {count:>8} {times[0]:>10.1f} '
              f'{times[1]:>10.1f} {times[0] / times[1]:>6.1f}')
    return 0 if ok else 1


if __name__ == '__main__':
    raise SystemExit(main())
