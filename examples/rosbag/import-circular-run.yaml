# ssmr import examples/rosbag/import-circular-run.yaml: read back the bag that
#   ssmr export examples/rosbag/circular-run
# wrote (examples/rosbag/circular-run-mcap, a ROS 2 bag in MCAP storage). The default topic
# map is the names ssmr export writes, so the import gives back circular-run's log.
# circular-run is 10 s of SMC-SS (oracle estimator) on the simulated grass, seed 0:
#   ssmr drive trajectories/circular.yaml -c smc-ss --estimator oracle --robot sim://grass
# cut to 10 s (manoeuvre.duration_s: 10). Paths are relative to this file.
bag: circular-run-mcap
out: ../../runs/imported/circular-run
