# Defaults of the options of the offline commands (`railvib <command>`, railvib_ros/cli/) that
# no other file holds: one section per command, each key an option (`--duration-s` is
# duration_s). The command line overrides single keys. SI units; every key carries its unit.

track-profile:
  duration_s: 30.0                       # length of the profile in seconds of running

defect-check:
  # track presets of track.yaml, one dipped joint each: the paper's three V-shaped defects
  # (2, 4 and 6 mrad on a smooth rail)
  track_presets: [paper_v_defect_1, paper_v_defect_2, paper_v_defect_3]

p2-check:
  track_support: jenkins_1974            # of vehicle.yaml: one layer, Jenkins et al.'s track
  speeds_m_per_s: [10.0, 20.0, 30.0]
  total_angles_rad: [0.002, 0.004, 0.006]   # the joints' total angles 2α
  rigid_ks3_n_per_m: 1.0e+11             # the rigid wheel: hub and wheelset move as one
  # the elastic-wheel runs, at the middle speed and angle
  ks3_n_per_m: [1.0e+7, 3.0e+7, 1.0e+8, 3.0e+8, 1.0e+9, 1.0e+10]

design-study:
  scheduler_connect_timeout_s: 5.0       # longest wait for a --scheduler to answer
