"""Geometry: SE(2) poses, BEV warping, rotated boxes."""
