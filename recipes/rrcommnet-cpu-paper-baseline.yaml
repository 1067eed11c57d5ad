# The paper's recipe on the CPU variant, where RESULTS.md's path to the recommended one starts:
# one fixed mean pixel (input-norm dataset), lr 1e-4, 32 frames from a 64-frame window, 220
# epochs of the default dataset's 300 training clips.
#
#   aqua-sim generate --out data
#   aqua-sim train --config recipes/rrcommnet-cpu-paper-baseline.yaml
data: data
out: runs/cpu-1h
model: rrcommnet-cpu
input-norm: dataset
lr: 1.0e-4
temporal-sampling: window
epochs: 220
batch: 8
workers: 0
cache-frames: true
val: none
