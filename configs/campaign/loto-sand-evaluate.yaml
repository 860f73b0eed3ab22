# Evaluate configs/campaign/loto-sand.yaml: per terrain (terrain_*.csv), the variants
# "smc-ss fallback=True" / "smc-ss fallback=False" against "smc fallback=True".
#   ssmr evaluate configs/campaign/loto-sand-evaluate.yaml   (-> runs/loto-sand-evaluate/)
output: ../../runs/loto-sand-evaluate
runs: ["../../runs/loto-sand/*-s*"]
duplicates: newest
group_by: [controller.estimator.fallback]
baseline: smc fallback=True
