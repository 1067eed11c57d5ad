# 2,400 more steps on data-4x from the end of rrcommnet-cpu-ft4x-e4.yaml (RESULTS.md [G], claim
# 2's models; 4,800 in all, a new warm-up and cosine from 3e-4).
#
#   aqua-sim train --config recipes/rrcommnet-cpu-ft4x-e8.yaml
data: data-4x
out: runs/cpu-80waters-ft4x-e8
init: runs/cpu-80waters-ft4x-e4/last.pt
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
