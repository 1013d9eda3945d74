# The elastic-layer design study, run by the `design_study` command
# (railvib_ros/cli/design_study.py, railvib_ros/analysis/design.py): which Ks3 and Cs3
# minimise hub vibration, dynamic wheel load, unloading and car-floor vibration, for which
# track and speed, and how sure is that answer. SI units; every key carries its unit.

vehicle_preset: physical          # of vehicle.yaml; its Ks3/Cs3 are replaced by the grid's

# The grid. Ks3 log-spaced over the range where the hub-wheelset coupling changes (real
# resilient wheels: 50-200 MN/m radial); Cs3 over two decades around the preset's 20 kN·s/m.
ks3_n_per_m: {log_start: 1.0e+6, log_stop: 1.0e+10, count: 9}
cs3_n_s_per_m: [2.0e+3, 2.0e+4, 2.0e+5]
speeds_m_per_s: [11.11, 22.22]    # 40 and 80 km/h

# Excitations: track presets of track.yaml, each synthesised anew for every seed (the seed
# replaces the preset's; a defect stays where the preset puts it). Random roughness (FRA 4 and
# 6, German low), rail corrugation (the paper's condition 2, 1.7-3.2 cm), and FRA 6 with a
# dipped joint. A preset given with a band in Hz keeps its wavelengths at other speeds.
excitations: [fra_class_4_metro, fra_class_6_metro, german_low_metro, paper_condition_2,
              fra_class_6_joint]
# The track under each wheel (track_supports of vehicle.yaml): the paper's rigid rail, and
# ballasted track (Zhai et al. 2004) spread over the rail seats, on which impacts have a track
# mass, pad and ballast to act on. Every support runs on the same synthesised inputs.
track_supports: [rigid, zhai_2004]
seed_count: 8                     # realisations per grid point (seeds 1..N)

duration_s: 12.0                  # model time per run
output_step_s: 0.001              # 1 kHz output; sub-steps = sample rate x output step
# metrics start once the rear axle has left the profile's fade-in (never before this):
analysis_start_s: 1.0
confidence: 0.9                   # the seed interval (5-95 %) and the confidence level
# Effects smaller than this fraction of the best mean are called equal, however sure: the
# radial stiffness of a resilient wheel's rubber varies by ±10-15 % between wheels of one type
# (a production tolerance), which moves the metrics by more than 5 % where Ks3 matters at all
equal_within_fraction: 0.05
# What a resilient wheel can be: its rubber compresses at most this much under the static
# wheel load (resilient wheels of 50-200 kN/mm radial compress ~0.4-1.5 mm under ~75 kN;
# Continental's wheel springs, continental-railway.com). The recommendations keep to the Ks3
# this allows; the stiffest Ks3 of the grid is the rigid wheel they are compared with
max_layer_compression_m: 1.5e-3
# linear: all Ks3 of a point at once (fast; contact loss from the linear law); hertz: each run
# on its own with Hertz contact (real loss of contact; ~60x slower at 10 kHz input)
contact_model: linear
