# Leave one terrain out (sand): SMC vs learned SMC-SS with the checkpoint trained on the other
# four terrains (configs/train/terrains/pioneer-3at-without-sand.yaml), on all five terrains,
# held-out seeds 0-9, with the fallback toward SMC on and off: the OOD score should rise on
# sand, and the fallback keep SMC-SS near SMC there. (The sweep drives SMC twice too: it
# ignores the key, and the evaluation pairs each variant with its SMC.)
#   ssmr train configs/train/terrains/pioneer-3at-without-sand.yaml
#   ssmr campaign configs/campaign/loto-sand.yaml             (-> runs/loto-sand/)
#   ssmr evaluate configs/campaign/loto-sand-evaluate.yaml
manoeuvres: [straight, circular, bow]
controllers: [smc, smc-ss]
estimator: learned
checkpoint: ../../runs/models/pioneer-3at-without-sand.pt
terrains: [grass, gravel, sand, clay, asphalt]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
sweep: {controller.estimator.fallback: [true, false]}
output_dir: ../../runs/loto-sand
