"""The embedded synthetic V2X world (docs/world.md).

config (validated settings, cache key) -> town (roads, buildings, routes) -> traffic (cars per
frame) -> agents (connected vehicles + RSU) -> lidar (ray casting) -> voxels (BEV grids) ->
scene (one scene's arrays) -> cache (verified files on disk).
"""
