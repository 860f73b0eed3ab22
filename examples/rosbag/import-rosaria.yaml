# ssmr import examples/rosbag/import-rosaria.yaml: a RosAria Pioneer 3-AT recording into a run folder.
# A template: record your robot (rosbag record / ros2 bag record) and set `bag` to it. Every
# key below is shown with its default except bag, out, topics.ground_truth and run.
# Paths are relative to this file.
bag: recordings/p3at-grass.bag   # ROS 1 .bag file, or a ROS 2 bag folder (sqlite3 or MCAP)
out: ../../runs/imported/p3at-grass  # the run folder to write (never over a drive's run)
robot: pioneer-3at               # geometry profile: wheel radius, track, x0 (Eqs. 9-15)
topics:                          # topic -> role (one topic, one role)
  command: {topic: /RosAria/cmd_vel}     # geometry_msgs/Twist (or TwistStamped): v_cmd, w_cmd
  odometry: {topic: /RosAria/pose}       # nav_msgs/Odometry: firmware (v, w) -> wheel speeds (Eq. 9)
  imu: {topic: /imu/data}                # sensor_msgs/Imu: orientation, rates, specific force
  ground_truth: {topic: /rtk/fix}        # sensor_msgs/NavSatFix (heading from the IMU) or nav_msgs/Odometry
  wheel_speeds:                          # sensor_msgs/JointState, used instead of odometry when in the bag
    topic: /joint_states
    left: [left_wheel_joint]             # mean velocity (rad/s) of each side's joints
    right: [right_wheel_joint]
  desired: {topic: /ssmr/desired}        # nav_msgs/Odometry, optional: tracking errors by Eqs. 23, 58
  columns_prefix: /ssmr/                 # std_msgs/Float64 /ssmr/<log column> (what ssmr export writes)
  run_record: /ssmr/run                  # std_msgs/String: the run.yaml of an export
run:                             # run.yaml identity (evaluate groups by manoeuvre and controller)
  manoeuvre: circular
  controller: smc
  trial: 1
  terrain: grass
cycle: command                   # command: a row per command message | rate: a row every 1/rate_hz s
rate_hz: 10.0                    # used by cycle: rate
stamps: header                   # header stamps where messages have one | bag: recording time
max_gap_s: 0.5                   # a needed topic silent for longer, or going back, is an error
label_window_s: 1.0              # velocity for the labels: least-squares slope over this window
