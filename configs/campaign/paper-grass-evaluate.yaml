# Evaluate the simulated paper experiment (configs/campaign/paper-grass.yaml).
runs: ["../../runs/paper-grass/*-s*"]
baseline: smc
