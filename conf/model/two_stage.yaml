# The release's two-stage recipe: start from a trained collaborative detector, freeze it and train
# only the compensator. Set init_from to the detector's checkpoint.
defaults:
  - default
  - _self_
init_from: null   # required: the trained detector's checkpoint (`latcoop fit` refuses a frozen part that nothing loads)
freeze: [encoder, fuser, head]
