# 5 more epochs from the end of rrcommnet-cpu-ft4x-e8.yaml (RESULTS.md [H], claim 3's models) on
# data-mix: instance 0 of data-4x (1,200 training clips) and data-colour's 600, whose robot
# colour is drawn per clip, joined as links (N: the 20 shipped training waters, RESULTS.md [H]):
#
#   aqua-sim generate --out data-colour --conditions $N --random-conditions 24 --seed 9 \
#       --robot-colour per-clip
#   python tools/join_view.py data-mix data-4x@0 data-colour
#   aqua-sim train --config recipes/rrcommnet-cpu-ft4x-e8-col.yaml
data: data-mix
out: runs/cpu-80waters-ft4x-e8-col
init: runs/cpu-80waters-ft4x-e8/last.pt
model: rrcommnet-cpu
frames: 16
crop-px: 64
epochs: 5
lr: 3.0e-4
batch: 8
workers: 0
cache-frames: true
val: none
fp32: true
seed: 0
