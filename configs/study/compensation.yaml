# The compensation study (issue 16): SMC, the paper's SMC-SS (Eqs. 53-54, unchanged) and SMC-YD
# (beyond the paper: yaw-rate deficit and lateral drift compensated separately), learned
# estimators, on grass and gravel, 30 seeds never used in training (training: 100-115; the
# paper experiment 0-9; the gain sweep 20-23). The pose is the paper's sensor set, RTK-GPS + IMU
# + odometry (robot.pose_source: fusion), not the simulator's truth (README, "Why SMC-SS loses
# heading on the simulated grass").
#   nice -n 10 ssmr campaign configs/study/compensation.yaml       (-> runs/study-compensation/)
#   ssmr evaluate configs/study/compensation-grass-evaluate.yaml    (and -gravel-)
#   ssmr stats configs/study/compensation-grass-stats.yaml          (and -gravel-)
manoeuvres: [straight, circular, bow]
controllers: [smc, smc-ss, smc-yd]
estimator: learned
terrains: [grass, gravel]
seeds: [200, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216, 217,
        218, 219, 220, 221, 222, 223, 224, 225, 226, 227, 228, 229]
pose_source: fusion
output_dir: ../../runs/study-compensation
