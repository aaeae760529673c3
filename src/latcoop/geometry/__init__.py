"""Geometry: SE(2) poses, BEV warping, rotated boxes.

- ``se2``: compose / inverse / relative / apply for batched ``(x, y, yaw)`` poses.
- ``warp``: ``warp_to_ego`` resamples BEV maps from a neighbour's frame into the ego's frame.
- ``boxes``: corners, area, anchor ``encode`` / ``decode``, ``transform_boxes`` by a pose.
- ``iou``: ``rotated_iou`` (pure torch, vectorised, exact to 1e-5 of shapely).
- ``nms``: greedy ``rotated_nms`` and its padded-batch form ``batched_rotated_nms``.
"""
