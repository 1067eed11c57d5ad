# rrcommnet-cpu-ft4x.yaml with 2,400 steps instead of 1,200 (RESULTS.md [E], claim 1's models):
# 4 epochs of data-4x from a finished rrcommnet-cpu.yaml run.
#
#   aqua-sim train --config recipes/rrcommnet-cpu-ft4x-e4.yaml
data: data-4x
out: runs/cpu-80waters-ft4x-e4
init: runs/cpu-80waters/last.pt
model: rrcommnet-cpu
frames: 16
crop-px: 64
epochs: 4
lr: 3.0e-4
batch: 8
workers: 0
cache-frames: true
val: none
fp32: true
seed: 0
