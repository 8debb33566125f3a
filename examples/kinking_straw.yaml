# The study's straw with the kink a hollow stem has (docs/straw-model.md section 7):
# elastic to Brazier's moment, then a hinge that tears after 0.05 rad.
#   demdoe straw-test bending --params examples/kinking_straw.yaml --json --out DIR
straw_kink_factor: 1.0
