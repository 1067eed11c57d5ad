# 1,200 more optimizer steps for a finished rrcommnet-cpu.yaml run, on four times its training
# clips (RESULTS.md [D]: 2 epochs of data-4x's 4,800): new AdamW state, 5 % warm-up, then
# cosine from 3e-4. Give the seed, --init and --out of the run it continues ([D]: seeds 1, 2).
#
#   aqua-sim generate --out data-4x --random-conditions 75 --instances 4
#   aqua-sim train --config recipes/rrcommnet-cpu-ft4x.yaml
#   aqua-sim train --config recipes/rrcommnet-cpu-ft4x.yaml --seed 1 \
#       --init runs/cpu-80waters-seed1/last.pt --out runs/cpu-80waters-seed1-ft4x
data: data-4x
out: runs/cpu-80waters-ft4x
init: runs/cpu-80waters/last.pt
model: rrcommnet-cpu
frames: 16
crop-px: 64
epochs: 2
lr: 3.0e-4
batch: 8
workers: 0
cache-frames: true
val: none
fp32: true
seed: 0
