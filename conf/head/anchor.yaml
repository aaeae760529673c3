# Anchor-based rotated-box head with a U-Net decoder (coperception style), CPU-sized.
name: anchor
channels: ${encoder.channels}        # C of the fused collaboration-layer map
skip_channels: ${encoder.widths}     # encoder skips, highest resolution first
stride: ${encoder.stride}            # stride of the fused map (cells)
range_m: ${data.grid.range}
cell: ${data.grid.cell}
anchors:                             # per-cell [length, width, yaw] (car-sized)
  - [4.5, 2.0, 0.0]
  - [4.5, 2.0, 1.5707963267948966]
output_stride: 2                     # anchors every 2 grid cells (paper: 1)
pos_iou: 0.6
neg_iou: 0.45
focal_alpha: 0.25
focal_gamma: 2.0
loc_loss: corner                     # corner | smooth_l1
cls_weight: 1.0
loc_weight: 1.0
score_threshold: 0.2                 # low so AP sees the whole precision-recall curve (the paper preset uses 0.7)
nms_iou: 0.1
max_detections: 64
pre_nms_top_k: 512
context: 3                           # residual dilated 3x3 blocks on the fused map (dilations 1, 2, 4, ...)
