# The default callbacks plus a picture of one fixed validation sample at every validation epoch
# (TensorBoard's val/picture; with another logger a PNG in the run folder's pictures/): the grids,
# ground truth and detections coloured true positive / false positive / missed. Off by default: it
# costs one forward pass and a matplotlib figure per validation.
defaults:
  - default
  - _self_
validation_picture:
  _target_: latcoop.run.callbacks.validation_picture.ValidationPicture
  folder: null         # the PNGs when no TensorBoard logger takes the figure (null: the run folder's pictures/)
  sample: 0            # index of the validation sample drawn
  every_n_epochs: 1
  iou: 0.5             # the AP matching's IoU threshold for the colours
  score_min: 0.3       # detections scoring below are not drawn
