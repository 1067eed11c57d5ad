# The recommended CPU recipe (RESULTS.md [A]): rrcommnet-cpu from random weights on the 80
# waters of data-big, 16 frames per input, 110 epochs, float32, decoded clips cached in memory
# (about 5.8 GB), every training water trained on and the last epoch kept.
#
#   aqua-sim generate --out data-big --random-conditions 75
#   aqua-sim train --config recipes/rrcommnet-cpu.yaml
#   aqua-sim train --config recipes/rrcommnet-cpu.yaml --seed 1 --out runs/cpu-80waters-seed1
data: data-big
out: runs/cpu-80waters
model: rrcommnet-cpu
frames: 16
epochs: 110
batch: 8
workers: 0
cache-frames: true
val: none
fp32: true
seed: 0
