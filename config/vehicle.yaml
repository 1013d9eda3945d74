# Vehicle presets for the 25-DOF elastic-wheel model. SI units throughout; every key carries
# its unit. Loaded (and validated) by railvib_ros.model.presets; the nodes, the CLI and the
# tests all read this file, so it is the one place where defaults live.
#
# Source: Table 1 of the paper ("Effect of elastic wheel on urban railway system with wheel-rail
# coupling vibration model"). See docs/model.md, "Presets and the paper's parameter problems".

default_preset: physical

# Table 2 of the paper: the twelve elastic-layer stiffnesses Ks3 of the study, as printed
# (N/m). The physically consistent preset sweeps them read as kN/m (sweep_ks3_scale below).
table2_ks3_n_per_m: [1420.0, 1620.0, 1820.0, 2020.0, 2220.0, 2420.0,
                     2620.0, 2820.0, 3020.0, 3220.0, 3420.0, 3620.0]

presets:
  # Table 1 exactly as printed, to re-run the paper's study. Physically absurd: the car sags
  # more than 100 m under gravity (loading it warns), because the stiffnesses are printed in
  # N/m where kN/m is meant.
  paper_as_printed:
    gravity_m_per_s2: 9.8
    car_mass_kg: 52000.0
    car_pitch_inertia_kg_m2: 2.31e+6
    car_roll_inertia_kg_m2: 1.31e+6
    bogie_mass_kg: 1600.0
    bogie_pitch_inertia_kg_m2: 3120.0
    bogie_roll_inertia_kg_m2: 2120.0
    wheelset_mass_kg: 1400.0
    wheelset_roll_inertia_kg_m2: 1220.0
    hub_mass_kg: 300.0              # Table 1 prints "kg·m²": a typo, it is a mass
    primary_stiffness_n_per_m: 1.87e+3
    primary_damping_n_s_per_m: 500.0
    secondary_stiffness_n_per_m: 1.72e+3
    secondary_damping_n_s_per_m: 500.0
    elastic_layer_stiffness_n_per_m: 1.42e+3   # Table 2, no. 1
    elastic_layer_damping_n_s_per_m: 270.0
    # what Ks3 and Cs3 may be set to, in this file and live: the paper's Table 2 as printed
    # (1.42e3-3.62e3 N/m) and Table 1's Cs3, with margin (this preset is not a real vehicle)
    elastic_layer_range:
      stiffness_n_per_m: [1.0e+3, 1.0e+4]
      damping_n_s_per_m: [0.0, 1.0e+4]
    axle_half_spacing_m: 1.25       # l1: axle to bogie pivot
    bogie_half_spacing_m: 9.0       # l2: bogie pivot to car centre
    primary_lateral_arm_m: 1.25     # b1
    secondary_lateral_arm_m: 2.0    # b2
    wheel_lateral_arm_m: 1.5        # bw
    wheel_radius_m: 0.45
    rail_head_radius_m: 0.3
    youngs_modulus_pa: 2.06e+11      # 2.06e+5 N/mm²
    poisson_ratio: 0.3
    hertz_coefficient: paper         # C_H: paper eq. 17a (1.189e11 N/m^1.5, k_H 1.546e9 N/m)
                                     # | zhai (Zhai's empirical conical-tread G: k_H 1.24e9)
    sweep_ks3_scale: 1.0

  # Physically consistent: Table 1 with stiffnesses read as kN/m (car sag 0.111 m, car bounce
  # 1.51 Hz: `model_info --preset physical`), realistic damping, real lateral arms and a real resilient-wheel stiffness.
  physical:
    gravity_m_per_s2: 9.8
    car_mass_kg: 52000.0
    car_pitch_inertia_kg_m2: 2.31e+6   # Table 1: radius of gyration 6.7 m, for bogie centres 18 m
    # Table 1's 1.31e+6 kg·m² is a radius of gyration of 5.0 m about the car's long axis, for a
    # body ~3 m wide and ~3.8 m tall (a uniform box: 1.4 m): a misprint. The Manchester
    # benchmark car (Iwnicki 1999, "The Manchester Benchmarks for Rail Vehicle Simulation",
    # Vehicle System Dynamics 31 suppl.: 32 t, Ixx 5.68e+4 kg·m²) has 1.33 m; the same radius
    # on 52 t gives 9.2e+4 kg·m²: car roll at 1.13 Hz (ζ 6.7 %), not 0.30 Hz (model-info).
    car_roll_inertia_kg_m2: 9.2e+4
    bogie_mass_kg: 1600.0
    bogie_pitch_inertia_kg_m2: 3120.0
    bogie_roll_inertia_kg_m2: 2120.0
    wheelset_mass_kg: 1400.0
    wheelset_roll_inertia_kg_m2: 1220.0
    hub_mass_kg: 300.0
    # 1.87e+3 "N/m" read as kN/m: 1.87 MN/m per axle box spring, inside the 1-2.5 MN/m of metro
    # primary suspensions.
    primary_stiffness_n_per_m: 1.87e+6
    # Read as kN·s/m the table gives 500 kN·s/m (ζ > 1, overdamped). Metro primary dampers are
    # 4-60 kN·s/m; 20 kN·s/m gives bogie bounce damping ratio ~0.3.
    primary_damping_n_s_per_m: 2.0e+4
    # 1.72e+3 "N/m" read as kN/m: 1.72 MN/m per air spring (a stiff but possible value; metro
    # secondaries are 0.4-1 MN/m). Car bounce 1.51 Hz (model_info).
    secondary_stiffness_n_per_m: 1.72e+6
    # 40 kN·s/m per side (of 4-60 kN·s/m): car bounce damping ratio ~0.13.
    secondary_damping_n_s_per_m: 4.0e+4
    # Real resilient wheels: 5e+7-2e+8 N/m radial per wheel; 1e+8 N/m is mid-range (static
    # deflection of the rubber 0.75 mm). The paper's Table 2 values read as kN/m (1.4-3.6 MN/m)
    # are what the sweep uses (sweep_ks3_scale).
    elastic_layer_stiffness_n_per_m: 1.0e+8
    # Rubber loss factor η ≈ 0.1 around 80 Hz: c = η·k/ω = 0.1·1e+8/(2π·80) ≈ 2e+4 N·s/m.
    elastic_layer_damping_n_s_per_m: 2.0e+4
    # What Ks3 and Cs3 may be set to, in this file and live. Resilient wheels: 50-200 kN/mm
    # radial (5e+7-2e+8 N/m; Continental's wheel springs, continental-railway.com, "Wheel
    # Springs"); highly resilient ones are softer. From 1e+7 N/m (a layer compressed 7.5 mm
    # under the 74.5 kN it carries: softer than any wheel) to 1e+10 N/m (6.5 x the contact
    # stiffness 1.546e+9 N/m: the layer is rigid there). Cs3 = η·Ks3/ω up to a loss factor
    # η of 0.5 at 80 Hz on the stiffest layer. The paper's Table 2 read as kN/m (1.4-3.6 MN/m,
    # the sweep) lies below: softer than a real wheel, it is an offline study only.
    elastic_layer_range:
      stiffness_n_per_m: [1.0e+7, 1.0e+10]
      damping_n_s_per_m: [0.0, 1.0e+7]
    axle_half_spacing_m: 1.25       # l1, Table 1 (bogie wheelbase 2.5 m)
    bogie_half_spacing_m: 9.0       # l2, Table 1 (bogie centres 18 m)
    primary_lateral_arm_m: 1.0      # b1: axle boxes 2.0 m apart, typical for standard gauge
    secondary_lateral_arm_m: 1.0    # b2: Table 1's 2 m read as the full air-spring spacing
    wheel_lateral_arm_m: 0.7465     # bw: half the 1.493 m contact spacing of 1435 mm gauge
    wheel_radius_m: 0.45
    rail_head_radius_m: 0.3
    youngs_modulus_pa: 2.06e+11
    poisson_ratio: 0.3
    hertz_coefficient: paper         # paper eq. 17a; zhai: Zhai's empirical G (docs/model.md)
    sweep_ks3_scale: 1000.0         # Table 2 read as kN/m

# The track under each wheel (CLI --track-support, simulator parameter track_support): lumped
# masses from the rail down, each on a spring-damper to the next, the last on the ground; they
# move with the wheel, and the contact acts between hub and rail mass. What each can and cannot
# predict: docs/model.md, "Track supports". Layers are per wheel, or per rail seat with
# `spread` (then lumped over the length 2/β that carries a wheel load: model/track_support.py).
default_track_support: rigid
track_supports:
  # the paper's: the rail is only an input (no track mass, no P2 force)
  rigid: {layers: []}
  # the equivalent track per wheel of the P2 formula of Jenkins et al. (1974), "The effect of
  # track and vehicle parameters on wheel/rail vertical dynamic forces", Railway Engineering
  # Journal 3(1), 2-16: the values quoted with it for rail on concrete sleepers
  jenkins_1974:
    layers:
      - {name: track, mass_kg: 245.0, stiffness_n_per_m: 1.5e+8, damping_n_s_per_m: 5.54e+4}
  # ballasted track per rail seat of Zhai, Wang & Lin (2004), "Modelling and experiment of
  # railway ballast vibrations", J. Sound Vib. 270, 673-683 (doi:10.1016/S0022-460X(03)00186-X):
  # 60 kg/m rail (60.64 kg/m over the 0.6 m bay), pad, half sleeper, ballast block, subgrade.
  # Lumped under a wheel: 2.89 seats, 81 MN/m static (`model_info --track-support zhai_2004`)
  zhai_2004:
    spread: {sleeper_spacing_m: 0.6, rail_bending_stiffness_n_m2: 6.624e+6}  # E·I of the rail
    # each layer's spring-damper is the one below it: rail pad, ballast, subgrade
    layers:
      - {name: rail, mass_kg: 36.384, stiffness_n_per_m: 6.5e+7, damping_n_s_per_m: 7.5e+4}
      - {name: sleeper, mass_kg: 125.5, stiffness_n_per_m: 1.3775e+8, damping_n_s_per_m: 5.88e+4}
      - {name: ballast, mass_kg: 531.4, stiffness_n_per_m: 7.75e+7, damping_n_s_per_m: 3.115e+4}

# How the model is integrated. Shared by the offline CLI and the simulator node. The defaults
# are the accurate ones: the rail continued between its samples by a quintic spline (C⁴,
# 7 samples of look-ahead) and integrated exactly; see docs/model.md, "Measured accuracy".
simulation:
  output_step_s: 0.001              # one output sample per 1 ms (1 kHz)
  substeps: 1                       # Newmark sub-steps per output step (exact needs none)
  contact_model: linear             # linear (paper, tangent stiffness at P0) | hertz
  integrator: exact                 # exact (matrix exponential) | newmark (paper, α=0.25, δ=0.5)
  rail_reconstruction: quintic_spline  # quintic_spline | linear (the paper's hold)
  # hertz: an input interval is retaken with finer sub-steps while its error estimate (the
  # difference of the contact force between the two sub-step sizes it is taken with) exceeds
  # its share of this (N per output step: each of n intervals a step gets 1/n)
  hertz_tolerance_n: 50.0
  # a ramped live change of Ks3/Cs3 compiles the system at stages this far apart (s, ~2 ms
  # each, linear contact) and blends between neighbouring stages every step
  elastic_layer_ramp_stage_s: 0.05
  # a live change of Ks3 is ramped over at least this (s) per decade it spans (whatever
  # stiffness_ramp_s says): on the default track 1e+7 <-> 1e+10 N/m in 3 s peaks within 0.8 %
  # of the runs at either stiffness, in 0.5 s at 2.5x (docs/ros_graph.md, the live parameters)
  elastic_layer_ramp_s_per_decade: 1.0
  # a stream segment that begins on a rail not at rest (a stream that moved, a simulator that
  # joined a running stream) is faded in from its first heights over this time (s), as the
  # generator fades its profile in at the start: the vehicle starts at rest, the rail does not
  segment_fade_in_s: 0.5
  absurd_static_deflection_m: 0.5   # loading warns when a suspension sags more than this
  # a step is flagged under_sampled (step record, /diagnostics WARN, analyze) within reach of
  # a wheel's rail sample whose 4th difference |Δ⁴r| exceeds this (m) at one sample a step,
  # x n^under_sampled_rate_exponent at n samples a step: an impact (a dip, a joint, a flat)
  # whose response the input rate cannot carry. Hertz contact against the same runs fed 4-10x
  # the samples (docs/accuracy.md, "Impacts"): at 1 sample a step the force error is ~0.17 %
  # of P0 per µm of |Δ⁴r| on cosine dips at 80 km/h, so 12 µm guards 2 % of P0 (the default
  # FRA class 5 track reaches 4.2 µm); at 10 samples a step (12 µm x 10^0.4 = 30 µm) every
  # unflagged one of 13 joints and flats at 40-120 km/h is within 1.6 % of P0. The flag
  # holds under_sampled_hold_s after the sample: after a contact loss the two runs part for
  # ~0.25 s (the bogie's response)
  under_sampled_fourth_difference_m: 1.2e-5
  under_sampled_rate_exponent: 0.4
  under_sampled_hold_s: 0.25

# Named schemes: the settings above with these overrides (CLI --scheme, node parameter scheme).
schemes:
  # the paper's own scheme, to re-run it as published: Newmark at 1 ms on a rail held linear
  # between samples (hub modes 26 % low, hub accelerations off by several %: docs/model.md)
  paper:
    integrator: newmark
    substeps: 1
    rail_reconstruction: linear
  # nonlinear Hertz contact (loss of contact, impact), on the exact propagator with adaptive
  # sub-steps
  hertz:
    contact_model: hertz
