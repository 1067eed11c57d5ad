# A cheaper CPU recipe: 40 waters (the default dataset's 20 and 20 more), the variant's 32
# frames, 110 epochs, decoded clips cached (about 3.3 GB).
#
#   aqua-sim generate --out data-more --random-conditions 25
#   aqua-sim train --config recipes/rrcommnet-cpu-40waters.yaml
data: data-more
out: runs/cpu-40waters
model: rrcommnet-cpu
epochs: 110
batch: 8
workers: 0
cache-frames: true
val: none
