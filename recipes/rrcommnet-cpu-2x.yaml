# Twice the training clips at half the epochs (RESULTS.md [C]): the same optimizer steps as
# the recommended recipe, on data-2x's 2,400 training clips of the same 80 waters.
#
#   aqua-sim generate --out data-2x --random-conditions 75 --instances 2
#   aqua-sim train --config recipes/rrcommnet-cpu-2x.yaml
data: data-2x
out: runs/cpu-80waters-2x
model: rrcommnet-cpu
frames: 16
epochs: 55
batch: 8
workers: 0
cache-frames: true
val: none
fp32: true
seed: 2
