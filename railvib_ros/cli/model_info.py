"""``railvib model-info``: print a preset's contact load, static deflections and modal frequencies,
on a rigid track or on a track support."""
from __future__ import annotations

import argparse
from typing import Sequence

from railvib_ros.cli.common import add_vehicle_arguments, run_cli
from railvib_ros.model.assembly import (
    assemble, dominant_dof, modal_frequencies_hz, static_equilibrium)
from railvib_ros.model.integrator import newmark_frequency_ratio
from railvib_ros.model.parameters import Integrator
from railvib_ros.model.presets import load_vehicle_config, static_deflection_warning
from railvib_ros.model.track_support import static_stiffness_n_per_m

__all__ = ['main']

PROG = 'railvib model-info'


def _report(arguments: argparse.Namespace) -> int:
    config = load_vehicle_config(arguments.config)
    name = arguments.preset or config.default_preset
    params = config.preset(name, track_support=arguments.track_support)
    settings = config.simulation
    matrices = assemble(params)
    contact = matrices.contact
    static = static_equilibrium(params)
    print(f'preset {name} ({config.source})')
    support = params.track_support
    if support is None:
        print('  track support               rigid (the rail is only an input)')
    else:
        print(f'  track support               {support.name}, static stiffness under a wheel '
              f'{static_stiffness_n_per_m(support.layers) / 1e6:.4g} MN/m')
        for layer in support.layers:
            print(f'    {layer.name:12s} {layer.mass_kg:9.4g} kg on '
                  f'{layer.stiffness_n_per_m / 1e6:9.4g} MN/m, '
                  f'{layer.damping_n_s_per_m / 1e3:8.4g} kN·s/m')
    print(f'  static wheel load P0        {contact.static_load_n:12.1f} N   (paper eq. 16)')
    source = 'Zhai, conical tread' if params.hertz_coefficient == 'zhai' else 'paper eq. 17a'
    print(f'  Hertz coefficient C_H       {contact.coefficient_n_per_m1_5:12.4g} N/m^1.5 '
          f'({source})')
    print(f'  contact tangent stiffness   {contact.tangent_stiffness_n_per_m:12.4g} N/m')
    print(f'  static contact compression  {contact.static_compression_m * 1e6:12.2f} µm')
    print('  static sag under gravity (m):')
    layers = support.layers if support else ()
    for dof in ('car_bounce', 'bogie1_bounce', 'wheelset1_bounce', 'hub_axle1_left_bounce',
                *(f'{layer.name}_axle1_left_bounce' for layer in layers)):
        print(f'    {dof:24s} {static.sag_m(dof):12.6g}')
    print('  element compression (m):')
    for element in ('secondary_bogie1_left', 'primary_axle1_left', 'elastic_layer_axle1_left',
                    'contact_axle1_left'):
        print(f'    {element:24s} {static.element_compression_m[element]:12.6g}')
    warning = static_deflection_warning(params, settings.absurd_static_deflection_m)
    if warning:
        print(f'  WARNING: {warning}')
    frequencies, shapes = modal_frequencies_hz(matrices)
    step_s = settings.model_step_s
    in_use = ('the exact propagator in use shows them at their frequency'
              if settings.integrator is Integrator.EXACT else 'the Newmark in use')
    print(f'  modal frequencies (linear contact; Newmark at {step_s * 1e3:g} ms shows them '
          f'at the ratio given; {in_use}):')
    for index, frequency in enumerate(frequencies):
        ratio = newmark_frequency_ratio(frequency, step_s)
        dof = dominant_dof(shapes[:, index], matrices.mass, matrices.dof_names)
        print(f'    {index + 1:2d} {frequency:10.3f} Hz  {dof:24s} ×{ratio:.4f}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``model_info``."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__)
    add_vehicle_arguments(parser)
    return run_cli(PROG, _report, parser, argv)


if __name__ == '__main__':
    raise SystemExit(main())
