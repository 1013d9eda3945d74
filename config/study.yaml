# The paper's stiffness study (its Table 2 x its three track conditions), run by the `sweep`
# command (railvib_ros/cli/sweep.py). SI units; every key carries its unit. Command-line
# options override single keys.

# Vehicle presets of vehicle.yaml to run, each a separate sweep.
vehicle_presets: [paper_as_printed, physical]

# Elastic-layer stiffnesses Ks3. `table2` takes table2_ks3_n_per_m of vehicle.yaml (the
# paper's Table 2, not repeated here) multiplied by each preset's sweep_ks3_scale (1 for
# paper_as_printed, 1000 for physical: Table 2 read as kN/m). A list of numbers (N/m) is used
# as given for every preset, e.g. [1.0e+6, 2.0e+6].
ks3_n_per_m: table2

# Track presets of track.yaml: the paper's conditions 1-3 (500-1100 / 700-1300 / 900-1500 Hz,
# peaks 0.2 / 0.1 / 0.08 mm, sampled at 10 kHz).
track_conditions: [paper_condition_1, paper_condition_2, paper_condition_3]

# Synthesis seeds; null runs each condition with its own seed from track.yaml. With several
# seeds the figures and the report average the metrics over the seeds.
seeds: null

duration_s: 10.0          # model time per run
output_step_s: 0.001      # 1 kHz output; sub-steps = track sample rate x output step (10)
integrator: exact         # exact (matrix exponential, the accurate default) | newmark (the paper's)

# Metrics are taken over [analysis_start_s, duration_s]: the rear axle, 20.5 m behind the
# front one, reaches the start of the faded-in profile after 0.92 s at 22.22 m/s.
analysis_start_s: 1.0
fluctuation_window_s: 0.1 # window of the peak envelope (fluctuation coefficient)
report_wheel: axle1_left  # the wheel of the paper-style figures and the report
excerpt_s: [5.0, 5.05]    # time span of the magnified time-history excerpt
