# ROS 2 parameters of the railvib_ros nodes (standard `node_name: ros__parameters:` form).
# Read by launch/railvib.launch.py and railvib_ros.harness.graph_runner (through railvib_ros.protocol.graph).
bag_recorder:
  ros__parameters:
    bag_path: ''                  # bag directory to create; empty: rosbag2_<UTC time> in cwd
    topics:                       # graph topics; relative ones in the recorder's namespace
      - railvib/vehicle/step
      - railvib/vehicle/step_layout  # the step record's field names (latched): self-describing
      - railvib/track/irregularity
    record_typed_topics: false    # also the 16 per-wheel AccelStamped/WrenchStamped topics
    step_records_from: step_batch # a step topic's records from the simulator's batches beside
                                  # it (batch_steps), one per message as on the step topic: the
                                  # same bag from 1/batch_steps of the messages | step
    storage: mcap                 # mcap or sqlite3
    qos_depth: 5000               # subscription history depth (messages), as the publishers
    executor: events              # events (EventsExecutor) or single (SingleThreadedExecutor)
    checkpoint_period_s: 0.05     # received messages put on disk this often (s): what a kill -9
                                  # can lose; bag_repair recovers the rest

# Track irregularity generator. The seed, speed, sample rate, band and scaling default to the
# preset's (config/track.yaml) and can be overridden here or with -p.
track_irregularity:
  ros__parameters:
    track_preset: ''              # '' = default_preset of track.yaml
    track_config_file: ''         # '' = the package's config/track.yaml
    chunk_samples: 50             # samples per message (50 ms at 1 kHz): each message costs
                                  # every node a callback (~0.1-0.3 ms of CPU), so 100 a
                                  # second were several % of a core each; the lead is 0.5 s
    unpaced_chunk_samples: 100    # ... at rate_scale 0: a lock-step run at 10-sample chunks
                                  # is bound by the messages at ~15x real time, at 100 ~30x
    rate_scale: 1.0               # at most this x real time; 0 = as fast as the consumers take
                                  # it (a lock-step run at the slowest node's speed)
    lead_s: 0.5                   # stream at most this far (s of track) ahead of the schedule
                                  # and of the slowest simulator: covers the 50-400 ms stalls
                                  # seen on the 2-core machine
    start_position_m: 0.0         # track position of the first sample; fade-in starts here
    duration_s: 0.0               # stop after this much track time (s); 0 = stream forever
    wait_for_nodes:               # stream once these are ready (matched both ways); the demo
      - vehicle_simulator         # and the launch file add bag_recorder when they record
    defects: []                   # added to the preset's (track.yaml), e.g. ["dipped_joint
                                  # position_m=120 total_angle_rad=0.01 length_m=1"]

# Vehicle simulator. Preset, Ks3 and Cs3 default to config/vehicle.yaml; substeps, contact model
# and integrator too when left 0 / ''.
vehicle_simulator:
  ros__parameters:
    vehicle_preset: ''            # '' = default_preset of vehicle.yaml
    track_support: ''             # '' = default_track_support of vehicle.yaml (rigid)
    vehicle_config_file: ''       # '' = the package's config/vehicle.yaml
    pacing: realtime              # realtime (locked to the wall clock) | lockstep
    scheme: ''                    # '' = vehicle.yaml's simulation settings | paper
    substeps: 0                   # model sub-steps per 1 ms step; 0 = vehicle.yaml's
    input_samples_per_step: 1     # 1, or = substeps for a stream at the sub-step rate
    contact_model: ''             # '' = vehicle.yaml's | linear | hertz
    integrator: ''                # '' = vehicle.yaml's | newmark | exact
    rail_reconstruction: ''       # '' = vehicle.yaml's | quintic_spline | linear
    publish_per_wheel: true       # the 16 typed AccelStamped/WrenchStamped topics, each only
                                  # while it has a subscriber (looked at every 100 steps)
    batch_steps: 100              # > 0: also the step records in batches of this many on
                                  # railvib/vehicle/step_batch (the recorder takes them from
                                  # there; high-rate consumers); 0 = not
    publish_clock: false          # publish the step times (as stamped) on /clock
    stamp_source: ros_clock       # header stamps: ros_clock = node clock at the first step
                                  # + simulation time (lines up with other sensors and the
                                  # bag's log time; re-set after a wait > max_catch_up_s) |
                                  # simulation = simulation time from 0
    max_bridge_s: 0.05            # gaps up to this (s of samples) bridged; longer: new segment
    wait_for_nodes: []            # first step once these are matched with the outputs both
                                  # ways; a full run (launch, demo) names bag_recorder
    wheel_flats: []               # e.g. ["axle1_left length_m=0.05"]: a fresh 50 mm flat
                                  # on that wheel (depth: the chord's sagitta, ~L²/8R);
                                  # shape=rounded [depth_m=] a worn one; start_m= optional
    max_queue_s: 10.0             # real time: a chunk beyond this much waiting input (s)
                                  # is refused whole (a gap, never a cut): >= 1 s
    max_catch_up_s: 1.0           # realtime: skip (and count) steps beyond this lateness (s)
    max_catch_up_rate: 2.0        # realtime: after a stall catch up at most this x real time,
                                  # so that depth-10 subscribers keep every step
    status_period_s: 1.0          # status message period (s, wall clock)
    match_timeout_s: 2.0          # before step 1 wait at most this (s) for discovered
                                  # subscribers to match the outputs
    lockstep_batch_steps: 100     # lock-step: steps mapped at once (a live change applies
                                  # between two such batches)
    tick_steps: 50                # realtime: steps per wake (at most batch_steps) while no
                                  # per-step output (step, per-wheel topics, /clock) has a
                                  # subscriber; 1 while one has
    stiffness_ramp_s: 0.5         # live Ks3/Cs3 changes spread over this time (s; 0 = at once)
