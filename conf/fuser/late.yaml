name: late
iou_threshold: 0.15   # NMS across agents: drop a box overlapping a higher-scored kept one above this IoU
max_detections: 100   # per sample after merging (0 = no cap)
