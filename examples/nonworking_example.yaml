# The lecture's "non-working" example of input-output linearization.
# Run:  torquelab linearize examples/nonworking_example.yaml --plot internal.png
name: nonworking_example
states: [x1, x2]
inputs: [u]
f: ["x1*x2", "x2"]
g: ["0", "1"]
h: ["x1"]
gains: [1, 1]   # the lecture's outer loop v = -y - y'
