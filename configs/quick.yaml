# Quick looks: a world model about ten times cheaper than the shipped one (160 px on
# the longer side, 100 iterations), for iterating on the benchmark's missions. Every
# reported figure is made on the shipped configuration (configs/default.yaml); on the
# first 24 PhotoBench-Sim missions of seed 0 the two agreed on 119 of 120 outcomes.
#   photoagent bench OUT --suite photobench --config configs/quick.yaml
#   make bench-photobench PRESET=quick
reconstruct:
  max_side: 160
  iterations: 100
