# Arguments of a run: `ros2 launch railvib_ros railvib.launch.py <name>:=<value>` (the launch
# file's defaults); read by railvib_ros.protocol.graph.launch_defaults.
namespace: ''            # namespace of the whole graph ('' = root); topics <namespace>/railvib/...
vehicles: 1              # more than 1: car1..carN namespaces, one simulator + generator each,
                         # one after the other on the same rail
car_spacing_m: 25.0      # car k starts (k-1) x this behind car 1 (m); 25 m is the length over
                         # couplers of a typical high-speed intermediate car (e.g. CRH380A)
record: true             # run bag_recorder: every vehicle's step + irregularity in one bag
bag_path: ''             # bag directory; '' = rosbag2_<UTC time> in the working directory
use_sim_time: false      # every node on /clock, published by car 1's simulator
params_file: ''          # node parameters; '' = the package's config/nodes.yaml
impacts: false           # true: impacts as the track gives them (joints, dips, flats): Hertz
                         # contact over impact_substeps sub-steps a step, each fed a sample of
                         # its own (the stream at impact_substeps x the step rate: 10 kHz);
                         # at 1 sample a step such steps are flagged under_sampled
impact_substeps: 10      # ... 10: forces within 0.1 % of P0 of the continuous 2 mm dip
                         # (docs/defects.md, "Impacts in the live graph")
