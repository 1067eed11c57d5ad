# The recommended recipe at 80 epochs instead of 110 (RESULTS.md [B]: seeds 0-9, and their
# two five-seed ensembles).
#
#   aqua-sim train --config recipes/rrcommnet-cpu-80ep.yaml --seed 3 --out runs/cpu-80waters-e80-seed3
data: data-big
out: runs/cpu-80waters-e80
model: rrcommnet-cpu
frames: 16
epochs: 80
batch: 8
workers: 0
cache-frames: true
val: none
fp32: true
seed: 0
